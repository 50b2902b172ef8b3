# Settings every `python -m proact.runtime` command that streams a session shares
# (check, run, record-study list this file in their `defaults`).
session: synth:60        # <folder> of a recorded session, or synth:<seconds> (seeded, deterministic)
ckpt: null               # backbone model.pt
controlnet: null         # ControlNet model.pt (intentions work only with one)
cognitive: heuristic     # heuristic|none|full|no_motivation|direct_llm|no_encoder (auto for record-study)
steps: ${core:DEFAULT_FLOW_STEPS}
seed: 0
seconds: null            # stop after this many session seconds (null: the whole session)
out: null
# per-chunk generation budget (s), which is also latency the schedule adds; null = measured
# at start (RuntimeConfig.budget_margin x the slowest warm-up chunk, at least budget_floor_s,
# at most one chunk)
budget_s: null
tempogram: ${core:DEFAULT_TEMPOGRAM}  # audio features; a checkpoint recording another mode is refused
# feature layout: auto (the one the checkpoint records) | proact | official (the authors'
# 181-d features); a checkpoint recording another layout is refused (proact.runtime.factories)
features: auto
# the robot: g1_23dof | g1_29dof (configs/robot/<name>.yaml; the 29-DoF MJCF from
# $PROACT_G1_29DOF_MJCF, else g1_29dof.xml beside $PROACT_G1_MJCF)
robot: g1_23dof
# new frames per chunk: 15 = 0.5 s (run, serve, check), 30 = 1 s (the paper's, which the
# Table 2 protocol keeps); the window is overlap + chunk_frames. 0.5 s: lower latency at the
# service's boundary, seams no worse (experiments/live/README.md)
chunk_frames: 15
overlap: ${core:DEFAULT_OVERLAP}
# clock=wall: a chunk that would miss its playback deadline takes its last solver step early
# (proact.motion.anytime) and is counted as hurried, instead of arriving late with frames
# dropped; the fast clock always runs every step
hurry: true
barge_in: false          # clock=wall: a user VAD stops the agent's speech and drops stale motion
vad: auto                # barge-in VAD: auto (WebRTC when the live extra is installed) | webrtc | energy
clock: fast              # fast: as fast as the CPU allows; wall: real time
# the generator network's dtype: auto = bf16 where the CPU has native bf16 matmuls
# (or on CUDA), else fp32; the solver state stays fp32 either way
dtype: auto
# torch.compile the generator's per-step networks (proact.motion.compiled), compiled before
# the clock starts; faster or slower depending on the machine (experiments/live/README.md)
compile: false
