# python -m proact.analysis kit: the observer and participant kits of the user study.
out: null           # required: the kit folder
observers: 150
participants: 10
topics: null        # comma-separated; null: the five paper topics (proact.analysis.__main__.TOPICS)
seed: 0
