# python -m proact.bench export-official: a run's decisions in the authors' prediction format.
run: null              # required: a run folder or one log file
out: null              # required: predictions.json
condition: null        # which condition's log (required when the run holds several)
plan: enforced         # enforced (the plan the policy executed) | raw (what the model returned)
