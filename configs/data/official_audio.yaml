# The authors' audio-motion release (G1 BVH + left/right WAV + state), as G1-23 clips
# (G1MotionFormat, D = 29). Made by: python data_prep/prepare_official.py src=<folder>
# (layout: proact/data/official/layout.py). Batches: motion (B,W,29), audio (B,W,362), prefix_len (B,).
_target_: proact.data.datamodule.AudioMotionDataModule
root: ${paths.data_dir}/official_audio
batch_size: 16        # CPU default
window: ${core:DEFAULT_WINDOW}
prefix_max: ${core:DEFAULT_OVERLAP}
# one normalisation over both official corpora, so a ControlNet trained on official_text
# attaches to this backbone with the same representation; "?" = included when it exists
stats_from: [ "${paths.data_dir}/official_audio", "?${paths.data_dir}/official_text" ]
