# python data_prep/annotate_seg.py: caption SeG clips with a vision-language model.
src: null                 # required: the SeG folder
sheet: null               # the SeG label sheet (null: found in src)
out: data/seg_captions.jsonl
model: gpt-4.1-mini
base_url: null            # any OpenAI-compatible server (null: api.openai.com)
api_key_env: OPENAI_API_KEY
frames: 6                 # stick-figure frames shown per clip
limit: 0                  # 0: every clip
concurrency: 4
timeout_s: 60.0
