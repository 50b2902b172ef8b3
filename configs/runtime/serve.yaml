# python -m proact.runtime serve: the motion service (proact.runtime.serve).
defaults: [common]
session: live:600        # live:<seconds> (silence; audio arrives by POST /audio), synth:<s> or a recorded folder
clock: wall
host: 127.0.0.1
port: 8765
protocol: proact         # proact (WS /motion, POST /audio ...) | official (the authors' /ws/motion, /api/v1/stream ...)
official_stats: null     # protocol=official: a stats.npz with motion_mean/motion_std (31,) of the release's
                         # output_scaler; null sends the 31 values unstandardised (flagged in every message)
# motion clients served at once; the next is closed with 1013 (try again later). Each client is
# a send per frame on the event loop that also feeds the real-time path (0: no limit)
max_clients: 32
max_queue: 60            # frames a WebSocket client may fall behind before its oldest are dropped
max_body_bytes: 8388608  # a larger request body gets 413 (8 MiB: about 4 min of 16 kHz pcm16 as base64)
handshake_timeout_s: 10.0  # a connection that has not sent a whole request by then is closed
keep_alive_s: 5          # uvicorn timeout_keep_alive: idle keep-alive HTTP connections are closed after this
max_header_bytes: 16384  # uvicorn h11_max_incomplete_event_size: a larger request head is refused
ws_ping_interval_s: 20.0 # WebSocket keep-alive pings (null: none)
ws_ping_timeout_s: 30.0  # a motion client that answers no ping for this long is dropped (longer than a stall test)
shutdown_drain_s: 3.0    # on SIGINT/SIGTERM: how long the clients' queues may take to deliver `end`
barge_in: true
cognitive: none
llm: {}
