# python -m proact.runtime.receive: a client of the motion service's WebSocket stream.
url: null                 # ws://host:port/motion (or host= and port=)
host: 127.0.0.1
port: null
frames: 0                 # stop after this many frames (0: until the stream ends)
out: received.bvh
timeout_s: 10.0
sink: none                # none | g1 (the simulated MuJoCo G1 plays every frame)
read_delay_s: 0.0         # a slow reader, for tests of the per-client queue
stall_s: 0.0              # stop reading for this long after the hello
