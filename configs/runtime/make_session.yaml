# python -m proact.runtime make-session: write a synthetic recorded session.
out: null      # required
seconds: 600.0
seed: 0
