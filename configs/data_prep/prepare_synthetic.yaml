# python data_prep/prepare_synthetic.py: the built-in synthetic dyadic corpora.
out: data
seed: 0
# audio-motion clips (synthdyad): 400 = 67 sessions, 282 train / 42 val / 76 test clips. 200 (until
# the tenth stop) left the backbone short of data: at the demo's 3,600 steps its train flow loss fell
# to ~0.04 against 0.064 on val, and the same recipe on 400 clips scores speed corr. 0.68 vs 0.61 on
# the same 76 test clips (2 training seeds) (experiments/table2_motion/recipe/README.md, "Fourth round")
n_clips: 400
n_text_clips: 640         # text-motion clips (synthdyad_text)
force: 0
progress: 1
text: 1                   # also build the text corpus
tempogram: ${core:DEFAULT_TEMPOGRAM}   # causal | centered: recorded in the manifest
