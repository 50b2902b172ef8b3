# Audio-motion clips of the built-in synthetic dyadic corpus (prepared automatically when
# missing: data_prep/prepare_synthetic.py). Batches: motion (B,W,D), audio (B,W,362),
# prefix_len (B,) -- see proact/data/datamodule.py.
_target_: proact.data.datamodule.AudioMotionDataModule
root: ${paths.data_dir}/synthdyad
batch_size: 16        # CPU default; experiment=backbone_paper_gpu uses 64
window: ${core:DEFAULT_WINDOW}          # frames per training window (the streaming 1 s setting: 30 cached + 30 new)
prefix_max: ${core:DEFAULT_OVERLAP}      # random clamped prefix prefix_min..30 so training matches the overlap clamp
prefix_min: 0            # the streaming generator always runs with a 30-frame prefix (a rest pose first)
# normalise over both synthetic corpora, so the backbone and the ControlNet trained on it
# share one representation (text gestures move joints the conversations barely use);
# "?" = included when it exists
stats_from: [ "${paths.data_dir}/synthdyad", "?${paths.data_dir}/synthdyad_text" ]
