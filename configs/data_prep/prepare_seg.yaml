# python data_prep/prepare_seg.py: SeG text-motion clips.
src: null                 # required: the SeG folder
sheet: null
out: data/seg
captions: null            # captions from annotate_seg.py (null: the label sheet's)
clip_len: ${core:CLIP_LEN}
seed: 0
force: false
