# python -m proact.eval speed suite=retarget: retargeting throughput (proact.eval.speed_retarget).
corpus: data/synthdyad
bvh: null                 # a BVH file or folder instead of the corpus
max_clips: 24
repeats: 3
warmup: 1
workers: 2
configs: [full, baseline]
mjcf: null
target_fps: null          # null: 500 on the synthdyad corpus, 1000 on real BVH files
