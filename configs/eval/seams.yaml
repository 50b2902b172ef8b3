# python -m proact.eval seams: seam continuity of streamed clips (proact.eval.seams).
model: null          # required: model.pt
data: null           # required: corpus folder
split: test
clips: 8
steps: ${core:DEFAULT_FLOW_STEPS}
overlap: ${core:DEFAULT_OVERLAP}   # the window grows with it: overlap + (DEFAULT_WINDOW - DEFAULT_OVERLAP) new frames
clamp: clean
prefix_attention: null   # isolated|full: override a checkpoint's (e.g. one trained before isolated prefix attention)
intention: null      # an intention switched on at chunk at_chunk and off two chunks later
at_chunk: 2
ramp: 0              # control ramp, in chunks
seam_blend: null     # frames of offset blending at each boundary (proact.motion.seam_blend); null = the checkpoint's
threads: 1
out: outputs/streaming_seams
