# python data_prep/prepare_photoreal.py: Photoreal (audio2photoreal) sessions as clips.
src: null                 # required: the downloaded dataset folder
out: data/photoreal
clip_len: ${core:CLIP_LEN}
joints: null              # the body-model .npz for joint rotations (BeatAlign, Div_kin)
force: false
