# python -m proact.analysis simulate: power and false-positive rates over simulated studies.
reps: 1000
seed: 0
out: null     # null: print only
