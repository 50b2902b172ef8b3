defaults:
  - default
accelerator: cpu
devices: 1
# a stage may set its own CPU recipe with top-level `cpu_max_steps` / `cpu_precision`
# (configs/stage/*.yaml; trainer=gpu ignores them). bf16-mixed autocast is ~1.4x faster per
# step on CPUs with AMX/AVX512-bf16; 32-true is the fallback for CPUs without bf16 support.
max_steps: ${oc.select:cpu_max_steps,400}
precision: ${oc.select:cpu_precision,32-true}
