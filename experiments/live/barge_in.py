"""Barge-in on a recorded session: user speech onset -> agent speech stopped, and the
switch to listening motion.

    .venv/bin/python experiments/live/barge_in.py seconds=240 vad=auto out=experiments/live/runs/barge_in

Synthesises a barge-in session (:func:`proact.runtime.session.synthesize_barge_in_session`:
the user talks over the agent in every agent turn of 2 s or more, with the planted onsets
kept), saves it, loads it back as a recorded session, and runs the wall-clock runtime with
``barge_in=True`` (small preset, 50 steps, the measured budget). The agent's verbal sink is
given an utterance at the start of every agent turn, so each barge-in has speech to stop.
Each planted onset is matched to the first barge-in decided within 1 s after it; the delay
is ``stopped_t - planted onset`` (both on the runtime's clock, which is session time).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
for p in (REPO, REPO / "experiments" / "live"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

import numpy as np  # noqa: E402
from latency import export_untrained  # noqa: E402

from proact.cli import parse_overrides, run_cli  # noqa: E402

DEFAULTS = {
    "seconds": 240.0,
    "seed": 3,
    "vad": "auto",
    "steps": 50,
    "preset": "small",
    "chunk_frames": 30,
    "compile": False,
    "out": "experiments/live/runs/barge_in",
}


class SpeakingAgent:
    """The verbal sink speaking one utterance per agent turn, each handed to it when its turn
    starts (as a dialogue system would), so a barge-in cuts the utterance playing and the
    queue holds only what was said before it."""

    def __new__(cls, turns: list[tuple[float, float]]):
        from proact.runtime.sinks import LoggingVerbalSink, VerbalEvent

        class _Sink(LoggingVerbalSink):
            def __init__(self) -> None:
                super().__init__()
                self.pending = sorted(turns)

            def _due(self, t: float) -> None:
                while self.pending and self.pending[0][0] <= t:
                    a, b = self.pending.pop(0)
                    self.events.append(
                        VerbalEvent(t=a, prefill="(agent turn)", interrupt=False, start_t=a, end_t=b)
                    )

            def speaking(self, t: float) -> bool:
                self._due(t)
                return super().speaking(t)

            def stop(self, t: float) -> int:
                self._due(t)
                return super().stop(t)

        return _Sink()


def match(onsets: list[float], events: list[dict], window_s: float = 1.0) -> list[dict]:
    """Each planted onset with the first barge-in stopped within ``window_s`` after it."""
    out = []
    for t in onsets:
        hit = next((e for e in events if t <= e["stopped_t"] < t + window_s), None)
        out.append(
            {
                "onset": t,
                "stopped_t": hit["stopped_t"] if hit else None,
                "delay_s": hit["stopped_t"] - t if hit else None,
                "listening_delay_s": (hit["listening_t"] - hit["stopped_t"])
                if hit and hit["listening_t"]
                else None,
            }
        )
    return out


def main(argv: list[str] | None = None) -> int:
    cfg = parse_overrides(sys.argv[1:] if argv is None else argv, DEFAULTS)
    from proact.data import synthdyad as syn
    from proact.inference import load_generator
    from proact.runtime.loop import DualSystemRuntime, RuntimeConfig
    from proact.runtime.session import RecordedSession, synthesize_barge_in_session
    from proact.runtime.sinks import RecorderSink

    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    sess = synthesize_barge_in_session(float(cfg["seconds"]), seed=int(cfg["seed"]))
    sess = RecordedSession.load(sess.save(out / "session"))  # a recorded session, from disk
    tl = syn.make_timeline(np.random.default_rng(int(cfg["seed"])), float(cfg["seconds"]))
    agent_turns = [(a, b) for who, a, b in tl.turns if who == "agent"]
    verbal = SpeakingAgent(agent_turns)
    ckpt = export_untrained(out / "model.pt", str(cfg["preset"]), "causal")
    n = int(cfg["chunk_frames"])
    gen = load_generator(
        ckpt, steps=int(cfg["steps"]), window=30 + n, overlap=30, compile=bool(cfg["compile"])
    )
    rt = DualSystemRuntime(
        gen,
        sess,
        motion_sinks=[RecorderSink()],
        verbal_sink=verbal,
        cfg=RuntimeConfig(clock="wall", chunk_frames=n, barge_in=True, vad=str(cfg["vad"])),
    )
    load0 = os.getloadavg()
    rep = rt.run()
    b = rep.barge_in or {}
    m = match(sess.barge_in_onsets, b.get("events", []))
    d = np.array([x["delay_s"] for x in m if x["delay_s"] is not None])
    lis = np.array([x["listening_delay_s"] for x in m if x["listening_delay_s"] is not None])
    res = {
        "config": cfg,
        "planted": len(sess.barge_in_onsets),
        "matched": int(len(d)),
        "barge_ins": b.get("barge_ins"),
        "user_onsets": b.get("user_onsets"),
        "vad": b.get("vad"),
        "onset_to_stop_median_s": float(np.median(d)) if len(d) else None,
        "onset_to_stop_p95_s": float(np.percentile(d, 95)) if len(d) else None,
        "onset_to_stop_max_s": float(d.max()) if len(d) else None,
        "stop_to_listening_chunk_median_s": float(np.median(lis)) if len(lis) else None,
        "stop_to_listening_chunk_max_s": float(lis.max()) if len(lis) else None,
        "bound_chunk_plus_tgen_p95_s": rt.chunk_s + rep.gen_ms_p95 / 1e3,
        "stale_chunks_dropped": b.get("stale_chunks_dropped"),
        "verbal_cut_or_flushed": b.get("verbal_flushed"),
        "late_chunks": rep.late_chunks,
        "dropped_frames": rep.dropped_frames,
        "latency_median_s": rep.latency_median_s,
        "matches": m,
        "machine": {"cpus": os.cpu_count(), "loadavg_before": load0, "loadavg_after": os.getloadavg()},
        "runtime": rep.summary(),
    }
    (out / "results.json").write_text(json.dumps(res, indent=1, default=float))
    print(
        json.dumps(
            {k: v for k, v in res.items() if k not in ("matches", "runtime", "config")},
            indent=1,
            default=float,
        )
    )
    return 0


if __name__ == "__main__":
    run_cli(main)
