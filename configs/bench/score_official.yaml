# python -m proact.bench score-official: any cognitive_predictions file, the authors' rule and proact's.
predictions: null      # required: a cognitive_predictions 1.0.0 JSON file
suite: official        # the official sessions it answers (official, proactbench_40.json or an imported folder)
cycle_s: null          # proact's rule in-window: cycle i ends at (i+1) x cycle_s; null: window not applied
out: null              # write the evaluation JSON here (null: print only)
