# SeG in the authors' text.json layout (bvh/ + text.json), as G1-23 text-motion clips with
# N(0, 1) audio, for the ControlNet on a data=official_audio backbone.
# Made by: python data_prep/prepare_official.py src=<folder> out=data/official_text
_target_: proact.data.datamodule.TextMotionDataModule
root: ${paths.data_dir}/official_text
batch_size: 16
window: ${core:DEFAULT_WINDOW}
prefix_max: ${core:DEFAULT_OVERLAP}
# crop stays random (the datamodule's default): SeG files carry no annotated gesture span
