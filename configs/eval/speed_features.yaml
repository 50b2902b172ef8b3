# python -m proact.eval speed suite=features: audio feature extraction per stream (proact.eval.speed_features).
duration_s: 60.0            # audio per measurement
rates: [48000, 16000]
chunk_s: 0.03333333333333333  # streaming chunk: one frame, 1 / FPS (tests/eval/test_speed_cli.py asserts it)
repeats: 5
warmup: 1
baseline_window_s: 5.0
baseline_every_s: 1.0
tempogram: centered
seed: 0
target_streaming_x: 100.0
numpy_path: true            # also time the streaming extractor without its numba kernels
# features=official (issue 28): the release's server feature path, timed per stream
official: false            # true: add the rows below (python -m proact.eval speed suite=features official=true)
official_window_s: 2.0      # the server's window (its usage line: --output_save_every_second 2)
official_duration_s: 20.0
target_official_x: 10.0
