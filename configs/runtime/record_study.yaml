# python -m proact.runtime record-study: videos of the user study's settings a-d.
defaults: [common]
out: outputs/runtime/study
configs: speech_only,motion,planner,full
seconds: 20
cognitive: auto   # the planner of c/d: the paper's when llm.model is given, else the flagged heuristic
llm: {}
