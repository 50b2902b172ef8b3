# python -m proact.bench rescore: recompute every metric from logs alone.
logs: null             # required: a run folder, its logs/ folder, or one .jsonl log
out: null              # null: <logs>/rescored
plots: false
# the dialogue judge of right behaviour (null: configs/bench/behaviour.yaml dialogue.judge)
judge: null            # minilm-similarity | llm-judge
# llm-judge only: the model that rates (the same keys as proactbench's), and its cassette
llm: null              # openai | local | replay
model: null            # or PROACT_LLM_MODEL
base_url: null         # or PROACT_LLM_BASE_URL
api_key_env: OPENAI_API_KEY
timeout_s: 30
cassette: null         # a folder: the judge's exchanges are kept in <cassette>/judge/dialogue.json
cassette_mode: replay  # record | replay | strict
