# python -m proact.runtime serve: the motion service (proact.runtime.serve).
defaults: [common]
session: live:600        # live:<seconds> (silence; audio arrives by POST /audio), synth:<s> or a recorded folder
clock: wall
host: 127.0.0.1
port: 8765
max_queue: 60            # frames a WebSocket client may fall behind before its oldest are dropped
barge_in: true
cognitive: none
llm: {}
