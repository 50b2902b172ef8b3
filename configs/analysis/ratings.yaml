# python -m proact.analysis.ratings: the older generic sheets (ANOVA/Tukey pairwise, Likert).
pairwise: null
likert: null
baseline: null     # the Likert reference condition (null: the first by name)
out: outputs/analysis
