# synthdyad retargeted to the Unitree G1-23 (G1MotionFormat: 23 joint angles + root pos/vel,
# D = 29). Made by: python data_prep/retarget_to_g1.py src=data/synthdyad out=data/synthdyad_g1
# Batches as for synthdyad: motion (B,W,29), audio (B,W,362), prefix_len (B,).
_target_: proact.data.datamodule.AudioMotionDataModule
root: ${paths.data_dir}/synthdyad_g1
batch_size: 32
window: ${core:DEFAULT_WINDOW}
prefix_max: ${core:DEFAULT_OVERLAP}
