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
budget_s: 1.0            # per-chunk compute budget of the streaming generator
clock: fast              # fast: as fast as the CPU allows; wall: real time
# the generator network's dtype: auto = bf16 where the CPU has native bf16 matmuls
# (or on CUDA), else fp32; the solver state stays fp32 either way
dtype: auto
