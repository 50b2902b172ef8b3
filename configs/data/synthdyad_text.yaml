# Text-motion clips (semantic gestures with noise audio and captions) for the ControlNet.
_target_: proact.data.datamodule.TextMotionDataModule
root: ${paths.data_dir}/synthdyad_text
batch_size: 16        # CPU default; experiment=backbone_paper_gpu uses 64
window: ${core:DEFAULT_WINDOW}
prefix_max: ${core:DEFAULT_OVERLAP}
# train windows around each clip's annotated gesture span (meta.gesture.span): a random
# 60-frame crop of a 150-frame clip misses much of its gesture but keeps its caption
crop: span
