# python -m proact.runtime run: the live-style runtime on the wall clock, streaming BVH.
defaults: [common]
out: outputs/runtime/run
port: 0            # BVH socket port (0: any free port, printed)
host: 127.0.0.1
llm: {}
