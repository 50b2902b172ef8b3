# python -m proact.bench schema: write the case JSON schema.
out: null              # null: the default suite's case.schema.json
