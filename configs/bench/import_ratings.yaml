# python -m proact.bench import-ratings: add annotator ratings to a run's table.
sheet: null            # required: the filled annotation CSV
results: null          # required: the run folder or its results.json
