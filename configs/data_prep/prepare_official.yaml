# python data_prep/prepare_official.py: the authors' audio-motion or SeG layout as G1 clips.
src: null                 # required: the folder in the authors' layout
out: null                 # required
kind: auto                # auto | audio | text
clip_len: ${core:CLIP_LEN}
test: []                  # session names held out for test
val: []
unannotated: error        # error | skip: a clip with no state/text annotation
seed: 0
force: false
robot: g1_23dof           # g1_23dof (29-value vectors) | g1_29dof (35: waist roll/pitch, wrist pitch/yaw too; configs/robot/)
