# python -m proact.eval speed suite=cognitive: bounded context and encoder/planner concurrency
# (proact.eval.speed_cognitive).
session_minutes: 60
token_cycle_s: 20.0
turn_every_s: 6.0
words_per_turn: 12
latencies: [[0.3, 0.5], [0.5, 0.5], [0.1, 0.8]]   # [encoder_s, planner_s] pairs
cycles: 8
warmup: 1
plot_path: outputs/speed/cognitive/tokens_per_cycle.png
tokenizer: auto   # auto: o200k_base BPE if bpe-openai is installed, else whitespace words
