# experiments/live/boundary_latency.py: the motion service measured at the user's boundary
# (issue 26): POST -> first conditioned frame, POST barge-in -> speech stopped, a burst of
# clients, /health t vs the playing frame's t at two warm-up lengths.
seconds: 600             # session length of the latency run (the service is started with a few s more)
chunk_frames: 15         # 15 = 0.5 s, 30 = 1 s
preset: small            # the untrained G1 DiT of experiments/live/latency.py::export_untrained
steps: ${core:DEFAULT_FLOW_STEPS}
period_s: 4.0            # one trial every period: latency trials and barge-in trials alternate
burst_clients: 200       # WebSocket clients that connect at once ...
burst_s: 10.0            # ... stay this long, then leave (0 clients: no burst)
max_clients: null        # the service's client limit (null: serve.yaml's; 0: no limit)
burst_at_s: 120.0        # session seconds after the first frame at which the burst starts
warmups: [0.0, 8.0]      # extra warm-up seconds (probe.SlowWarmup) of the /health-t runs; [] to skip
warmup_run_s: 30.0       # session length of each of those runs
port: 8781
out: experiments/live/runs/boundary
