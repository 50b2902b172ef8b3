# python data_prep/prepare_synthetic.py: the built-in synthetic dyadic corpora.
out: data
seed: 0
n_clips: 200              # audio-motion clips (synthdyad)
n_text_clips: 640         # text-motion clips (synthdyad_text)
force: 0
progress: 1
text: 1                   # also build the text corpus
tempogram: ${core:DEFAULT_TEMPOGRAM}   # causal | centered: recorded in the manifest
