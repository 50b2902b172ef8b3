# Text-motion clips (semantic gestures with noise audio and captions) for the ControlNet.
_target_: proact.data.datamodule.TextMotionDataModule
root: ${paths.data_dir}/synthdyad_text
batch_size: 16        # CPU default; experiment=backbone_paper_gpu uses 64
window: 60
prefix_max: 30
