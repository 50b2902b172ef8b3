# python -m proact.demo (make demo): the main job end to end on the synthetic corpus.
out: outputs/demo
data: data
quick: false              # true: a few training steps per model (minutes, not tens of minutes)
seed: 0
steps: all                # all, or comma-separated step names
check_seconds: 60         # the deployment check's synthetic session
