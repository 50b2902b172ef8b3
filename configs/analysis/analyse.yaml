# python -m proact.analysis analyse (also python -m proact.runtime analyse): user-study statistics.
observer_sheet: null       # with observer_key
observer_key: null
participant_sheet: null    # with participant_key
participant_key: null
alpha: 0.05
out: outputs/analysis
# the older generic sheets (proact.analysis.ratings): pairwise= and/or likert=, baseline=
pairwise: null
likert: null
baseline: null
