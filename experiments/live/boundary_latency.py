"""The motion service measured at the user's boundary (issue 26).

    .venv/bin/python experiments/live/boundary_latency.py seconds=600 chunk_frames=15 out=experiments/live/runs/boundary_600s_c15
    .venv/bin/python experiments/live/boundary_latency.py seconds=180 chunk_frames=30 burst_clients=0 out=...

(defaults: configs/runtime/boundary_latency.yaml). ``python -m proact.runtime serve`` runs in
a subprocess on 127.0.0.1 (an untrained small-preset G1 DiT, the service's defaults: live
session, barge-in on, VAD auto); this process is the user: one WebSocket reader for the
whole session, and every ``period_s`` a trial, alternating

* **latency**: a 0.6 s speech burst POSTed on the user channel (agent silent); POST -> the
  first frame conditioned on its onset (:mod:`proact.runtime.probe` defines it);
* **barge-in**: 2.5 s of agent speech POSTed, 0.8 s later a user burst; POST -> the
  ``interrupt`` message (the agent's speech stopped).

``/health`` is polled every second: its ``t`` minus the ``t`` (and the ``audio_t``) of the
frame being played. At ``burst_at_s``, ``burst_clients`` WebSocket clients connect at once
(from a child process), read for ``burst_s`` and leave; the reader's audio -> motion latency
(receive time minus the instant its ``audio_t`` was due) is followed before, during and
after. Then, in this process (probe.ServiceThread), two short runs whose warm-up is
lengthened by ``warmups`` seconds measure /health t vs the playing frame's t again.

Writes ``results.json``, ``summary.md`` and ``latency.png`` (distributions) under ``out``;
progress lines every 30 s. Times are ``time.perf_counter`` of this process.
"""

from __future__ import annotations

import asyncio
import json
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
for p in (REPO, REPO / "experiments" / "live"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

import numpy as np  # noqa: E402
from latency import export_untrained  # noqa: E402

from proact.cli import parse_command, run_cli  # noqa: E402
from proact.core.constants import FPS  # noqa: E402
from proact.runtime import probe  # noqa: E402


def _stats(x: list[float]) -> dict:
    a = np.asarray([v for v in x if v is not None], np.float64)
    if not len(a):
        return {"n": 0, "median_s": None, "p95_s": None, "max_s": None}
    return {
        "n": int(len(a)),
        "median_s": float(np.median(a)),
        "p95_s": float(np.percentile(a, 95)),
        "min_s": float(a.min()),
        "max_s": float(a.max()),
    }


def _burst_clients(url: str, n: int, hold_s: float) -> None:
    """``n`` WebSocket clients connecting at once, reading for ``hold_s``, then leaving (child process)."""
    import websockets

    async def one() -> None:
        try:
            async with websockets.connect(url, open_timeout=30, max_queue=None) as ws:
                end = time.monotonic() + hold_s
                while time.monotonic() < end:
                    try:
                        await asyncio.wait_for(ws.recv(), timeout=max(0.01, end - time.monotonic()))
                    except TimeoutError:
                        break
        except Exception:  # noqa: BLE001 - a refused client is counted by the service, not here
            pass

    async def all_() -> None:
        await asyncio.gather(*[one() for _ in range(n)])

    asyncio.run(all_())


def start_service(cfg: dict, out: Path, ckpt: Path) -> tuple[subprocess.Popen, str]:
    port = int(cfg["port"])
    cmd = [
        sys.executable,
        "-m",
        "proact.runtime",
        "serve",
        f"ckpt={ckpt}",
        f"session=live:{float(cfg['seconds']) + 30}",
        f"port={port}",
        f"steps={cfg['steps']}",
        f"chunk_frames={cfg['chunk_frames']}",
        f"out={out / 'service'}",
        *([f"max_clients={cfg['max_clients']}"] if cfg["max_clients"] is not None else []),
    ]
    proc = subprocess.Popen(
        cmd,
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        stdout=open(out / "service.log", "w"),
        stderr=subprocess.STDOUT,
    )
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        try:
            probe.wait_running(base, timeout_s=5)
            return proc, base
        except Exception:  # noqa: BLE001 - not up yet
            if proc.poll() is not None:
                raise SystemExit(
                    f"the service exited ({proc.returncode}); see {out / 'service.log'}"
                ) from None
            time.sleep(0.5)
    raise SystemExit("the service did not start in 300 s")


class Session:
    """One latency run: the reader, the trials, the health polls, the burst."""

    def __init__(self, cfg: dict, base: str) -> None:
        import httpx

        self.cfg, self.base = cfg, base
        self.http = httpx.Client(timeout=10.0)
        self.sr = 16000
        self.user = probe.speech_burst(0.6, self.sr)
        self.agent = probe.speech_burst(2.5, self.sr, seed=1, channel=0)
        self.rec, self.stop = probe.Recording(), threading.Event()
        url = base.replace("http", "ws") + "/motion"
        self.reader = threading.Thread(
            target=lambda: asyncio.run(probe.record(url, self.stop, self.rec)), daemon=True
        )
        self.trials: list[dict] = []
        self.health: list[dict] = []
        self.loads: list[tuple[float, float]] = []
        self.burst: dict = {}

    def latency_trial(self) -> None:
        t_post, ans, code = probe.post_audio(self.base, "user", self.user, self.sr, self.http)
        self.trials.append({"kind": "latency", "t_post": t_post, "at": ans.get("at"), "code": code})

    def barge_trial(self) -> None:
        probe.post_audio(self.base, "agent", self.agent, self.sr, self.http)
        time.sleep(0.8)
        t_post, ans, code = probe.post_audio(self.base, "user", self.user, self.sr, self.http)
        self.trials.append({"kind": "barge_in", "t_post": t_post, "at": ans.get("at"), "code": code})

    def poll_health(self) -> None:
        t = time.perf_counter()
        h = self.http.get(f"{self.base}/health").json()
        playing = self.rec.playing_at(t)
        if playing is not None and h.get("t") is not None:
            self.health.append(
                {
                    "t": h["t"],
                    "minus_frame_t": h["t"] - playing["t"],
                    "minus_audio_t": h["t"] - playing["audio_t"] if playing["audio_t"] is not None else None,
                }
            )

    def run(self) -> None:
        self.reader.start()
        t0 = time.perf_counter()
        dur, period = float(self.cfg["seconds"]), float(self.cfg["period_s"])
        next_trial, next_health, next_print, k = t0 + 2.0, t0 + 1.0, t0 + 30.0, 0
        burst_at = t0 + float(self.cfg["burst_at_s"])
        while (now := time.perf_counter()) < t0 + dur - 3.0:
            if int(self.cfg["burst_clients"]) and not self.burst and now >= burst_at:
                self._start_burst()
            if now >= next_health:
                self.poll_health()
                next_health += 1.0
            if now >= next_trial:
                (self.latency_trial if k % 2 == 0 else self.barge_trial)()
                k += 1
                # from now, not from the slot: a trial that waited on a busy service is not
                # followed by back-to-back ones (a barge-in would then drop the latency trial's motion)
                next_trial = time.perf_counter() + period
            if now >= next_print:
                self.progress(now - t0)
                next_print += 30.0
            time.sleep(0.02)
        time.sleep(3.0)
        self.stop.set()
        self.reader.join(10)
        if self.burst.get("proc") is not None:
            self.burst["proc"].join(30)
            self.burst.pop("proc")

    def _start_burst(self) -> None:
        url = self.base.replace("http", "ws") + "/motion"
        ctx = mp.get_context("spawn")
        proc = ctx.Process(
            target=_burst_clients,
            args=(url, int(self.cfg["burst_clients"]), float(self.cfg["burst_s"])),
            daemon=True,
        )
        self.burst = {"t_start": time.perf_counter(), "proc": proc}
        proc.start()
        print(
            f"burst: {self.cfg['burst_clients']} clients connecting for {self.cfg['burst_s']} s", flush=True
        )

    def progress(self, elapsed: float) -> None:
        res = self.measure()
        load = os.getloadavg()[0]
        self.loads.append((elapsed, load))
        print(
            f"[{elapsed:5.0f} s] frames {len(self.rec.frames)}  latency trials {res['post_to_frame']['n']} "
            f"(median {res['post_to_frame']['median_s']})  barge-ins {res['barge_in']['n']} "
            f"(median {res['barge_in']['median_s']})  load {load:.2f}",
            flush=True,
        )

    def measure(self) -> dict:
        """The figures from the stamps so far (see the module docstring)."""
        lat, barge, served = [], [], []
        quiet = self._outside_burst
        for tr in self.trials:
            if tr["code"] != 200 or tr["at"] is None:
                continue
            if tr["kind"] == "latency":
                got = self.rec.first_conditioned(tr["at"], after=tr["t_post"])
                lat.append(
                    (got[0] - tr["t_post"], quiet(tr["t_post"])) if got else (None, quiet(tr["t_post"]))
                )
                if got:
                    served.append(got[1]["t"] - tr["at"])
            else:
                got = self.rec.first_interrupt(tr["t_post"], source="user_interrupt")
                ok = got is not None and got[0] - tr["t_post"] < 2.0
                barge.append((got[0] - tr["t_post"]) if ok else None)
        return {
            "post_to_frame": _stats([v for v, _ in lat]),
            "post_to_frame_outside_burst": _stats([v for v, q in lat if q]),
            "post_to_frame_missed": sum(1 for v, _ in lat if v is None),
            "service_at_to_frame_t": _stats(served),
            "barge_in": _stats(barge),
            "barge_in_missed": sum(1 for v in barge if v is None),
            "health_minus_frame_t": _stats([h["minus_frame_t"] for h in self.health]),
            "health_minus_audio_t": _stats([h["minus_audio_t"] for h in self.health]),
        }

    def _outside_burst(self, t: float) -> bool:
        t0 = self.burst.get("t_start")
        return t0 is None or not (t0 - 1.0 <= t <= t0 + float(self.cfg["burst_s"]) + 30.0)

    def reader_latency(self) -> dict:
        """Per fresh frame: receive time minus the instant its audio was due, on this clock.

        The service's frame carries its publish time on the session clock (``t``) and in unix
        time; the session origin on this process's clock is the receive time minus ``t`` of
        the frame received soonest after publishing (the smallest difference)."""
        fr = [(rt, m) for rt, m in self.rec.frames if not m.get("held") and m.get("audio_t") is not None]
        if not fr:
            return {}
        origin = min(rt - m["t"] for rt, m in fr)
        t = np.array([rt for rt, _ in fr])
        lat = np.array([rt - (origin + m["audio_t"]) for rt, m in fr])
        out = {"origin_note": "latency = receive - (origin + audio_t); origin = min(receive - t)"}
        t0 = self.burst.get("t_start")
        if t0 is not None:
            b = float(self.cfg["burst_s"])
            windows = {
                "before": (t0 - 20, t0),
                "during": (t0, t0 + b),
                "after_10s": (t0 + b + 10, t0 + b + 20),
                "after_30s": (t0 + b + 30, t0 + b + 40),
                "after_60s": (t0 + b + 60, t0 + b + 70),
            }
            out["burst"] = {
                k: float(np.median(lat[(t >= a) & (t < z)])) if ((t >= a) & (t < z)).any() else None
                for k, (a, z) in windows.items()
            }
            before = out["burst"]["before"]
            rolled = [
                (tt - t0, float(np.median(lat[(t >= tt - 3) & (t < tt)])))
                for tt in np.arange(t0 + b, t[-1], 1.0)
                if ((t >= tt - 3) & (t < tt)).any()
            ]
            back = next((s for s, v in rolled if before is not None and abs(v - before) <= 0.1), None)
            out["burst"]["recovered_after_s"] = back  # seconds after the burst began
            out["series"] = rolled
        out["all"] = _stats(list(lat))
        return out


def chunk_timing(log: list[dict], sess: Session, barge_events: list[dict]) -> dict:
    """Where the late chunks fall: each one's wait for the generator (start - audio ready),
    wall and thread-CPU compute, overrun past its deadline, and whether it was in the
    burst or within 1 s after a barge-in onset; the compute quantiles over every chunk."""
    if not log:
        return {"measured": False, "note": "the service wrote no chunk log"}
    fr = [(rt, m) for rt, m in sess.rec.frames if m.get("t") is not None]
    origin = min(rt - m["t"] for rt, m in fr) if fr else None
    t0 = sess.burst.get("t_start")
    burst = None if t0 is None or origin is None else (t0 - origin, t0 - origin + float(sess.cfg["burst_s"]))
    onsets = np.array([e["onset_t"] for e in barge_events]) if barge_events else np.zeros(0)

    def detail(c: dict) -> dict:
        near = onsets[(onsets <= c["gen_start"]) & (onsets >= c["gen_start"] - 1.0)]
        return {
            "index": c["index"],
            "audio_ready": c["audio_ready"],
            "wait_s": c["gen_start"] - c["audio_ready"],
            "gen_s": c["gen_s"],
            "cpu_s": c.get("cpu_s"),
            "overrun_s": c["gen_end"] - c["deadline"],
            "solver_steps": c.get("solver_steps"),
            "in_burst": bool(burst and burst[0] - 1.0 <= c["gen_start"] <= burst[1] + 5.0),
            "after_barge_in": bool(near.size),
        }

    full = int(sess.cfg["steps"])
    gen = np.array([c["gen_s"] for c in log])
    cpu = np.array([c.get("cpu_s", np.nan) for c in log], dtype=float)
    q = (50, 99, 99.9, 100)
    return {
        "measured": True,
        "chunks": len(log),
        "burst_session_s": burst,
        "gen_ms": {f"p{k:g}": float(np.percentile(gen, k) * 1e3) for k in q},
        "cpu_ms": {f"p{k:g}": float(np.nanpercentile(cpu, k) * 1e3) for k in q}
        if np.isfinite(cpu).any()
        else None,
        "late": [detail(c) for c in log if c["late"]],
        "hurried": [detail(c) for c in log if (c.get("solver_steps") or full) < full],
        "solver_steps": full,
        "slowest": [detail(c) for c in sorted(log, key=lambda c: -c["gen_s"])[:5]],
    }


def warmup_runs(cfg: dict, ckpt: Path) -> list[dict]:
    """/health t vs the playing frame's t with the warm-up lengthened by each of ``warmups`` s."""
    from proact.cli import load_defaults
    from proact.runtime.__main__ import _generator, runtime_config
    from proact.runtime.loop import DualSystemRuntime
    from proact.runtime.serve import ServeLimits, build_app
    from proact.runtime.session import live_session
    from proact.runtime.sinks import LoggingVerbalSink

    out = []
    for extra in cfg["warmups"]:
        scfg = {**load_defaults("runtime/serve"), "steps": cfg["steps"], "chunk_frames": cfg["chunk_frames"]}
        gen = probe.SlowWarmup(_generator(str(ckpt), scfg), float(extra))
        rt = DualSystemRuntime(
            gen,
            live_session(f"live:{float(cfg['warmup_run_s']) + 20}"),
            verbal_sink=LoggingVerbalSink(),
            cfg=runtime_config(scfg, clock="wall"),
        )
        limits = ServeLimits.from_cfg(scfg)
        t0 = time.perf_counter()
        svc = probe.ServiceThread(build_app(rt, limits), limits).start()
        probe.wait_running(svc.base, timeout_s=300)
        warm = time.perf_counter() - t0
        s = Session({**cfg, "seconds": cfg["warmup_run_s"], "burst_clients": 0, "period_s": 1e9}, svc.base)
        s.run()
        svc.stop()
        m = s.measure()
        out.append(
            {
                "extra_warmup_s": float(extra),
                "startup_to_running_s": warm,
                "health_minus_frame_t": m["health_minus_frame_t"],
                "health_minus_audio_t": m["health_minus_audio_t"],
            }
        )
        print(
            f"warm-up +{extra:g} s (start -> running {warm:.1f} s): /health t - frame t median "
            f"{m['health_minus_frame_t']['median_s']}, - audio_t median {m['health_minus_audio_t']['median_s']}",
            flush=True,
        )
    return out


def plot(out: Path, session: Session, res: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = session.measure()
    lat = [
        r
        for r in (
            session.rec.first_conditioned(t["at"], after=t["t_post"])
            for t in session.trials
            if t["kind"] == "latency" and t["code"] == 200
        )
        if r
    ]
    post = [
        r[0] - t["t_post"]
        for r, t in zip(
            lat, [t for t in session.trials if t["kind"] == "latency" and t["code"] == 200], strict=False
        )
    ]
    barge = [
        got[0] - t["t_post"]
        for t in session.trials
        if t["kind"] == "barge_in" and t["code"] == 200
        if (got := session.rec.first_interrupt(t["t_post"], source="user_interrupt"))
        and got[0] - t["t_post"] < 2
    ]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    ax[0].hist(post, bins=30)
    ax[0].set(
        title=f"POST -> first conditioned frame (median {m['post_to_frame']['median_s'] or float('nan'):.2f} s)",
        xlabel="s",
    )
    ax[1].hist(barge, bins=30, color="C1")
    ax[1].set(
        title=f"POST barge-in -> speech stopped (median {m['barge_in']['median_s'] or float('nan'):.3f} s)",
        xlabel="s",
    )
    series = res.get("reader_latency", {}).get("series", [])
    if series:
        ax[2].plot([s for s, _ in series], [v for _, v in series])
        ax[2].axvspan(-float(session.cfg["burst_s"]), 0, color="C3", alpha=0.2, label="burst")
        ax[2].set(
            title="reader latency (3 s median) after the burst", xlabel="s after the burst ended", ylabel="s"
        )
    fig.tight_layout()
    fig.savefig(out / "latency.png", dpi=100)


def _sec(v: float | None) -> str:
    return "-" if v is None else f"{v:.3f} s"


def summary_md(res: dict) -> str:
    m, c = res["figures"], res["config"]
    lines = [
        f"# Boundary latency ({c['seconds']:g} s, {c['chunk_frames'] / FPS:g} s chunks)",
        "",
        f"Load average (1 min) before {res['machine']['loadavg_before'][0]:.2f}, after "
        f"{res['machine']['loadavg_after'][0]:.2f}, during {res['machine']['loadavg_during']} on "
        f"{res['machine']['cpus']} CPUs.",
        "",
        "| figure | n | median | p95 | max |",
        "|---|---:|---:|---:|---:|",
    ]
    for k in (
        "post_to_frame",
        "post_to_frame_outside_burst",
        "service_at_to_frame_t",
        "barge_in",
        "health_minus_frame_t",
        "health_minus_audio_t",
    ):
        s = m[k]
        lines.append(f"| {k} | {s['n']} | {_sec(s['median_s'])} | {_sec(s['p95_s'])} | {_sec(s['max_s'])} |")
    lines += [
        "",
        f"Missed: {m['post_to_frame_missed']} latency trials, {m['barge_in_missed']} barge-ins.",
        f"Runtime: {res['runtime']}",
        f"Chunk compute: {res['chunk_timing'].get('gen_ms')} ms wall, {res['chunk_timing'].get('cpu_ms')} ms CPU",
        f"Late chunks: {res['chunk_timing'].get('late')}",
        f"Hurried chunks (solver finished early to meet the deadline, of "
        f"{res['chunk_timing'].get('solver_steps')} steps): {res['chunk_timing'].get('hurried')}",
        f"Burst: {res['reader_latency'].get('burst')}",
        f"Clients at the end: {res['health_at_end']}",
        f"Warm-up runs: {res['warmups']}",
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    import logging

    logging.getLogger("httpx").setLevel(logging.WARNING)  # one line per request would bury the progress lines
    cfg = parse_command(sys.argv[1:] if argv is None else argv, "runtime/boundary_latency")
    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    ckpt = export_untrained(out / "model.pt", str(cfg["preset"]), "causal")
    load0 = os.getloadavg()
    proc, base = start_service(cfg, out, ckpt)
    print(f"service running on {base}; {cfg['seconds']:g} s session", flush=True)
    sess = Session(cfg, base)
    sess.run()
    figures = sess.measure()
    health = sess.http.get(f"{base}/health").json()
    proc.send_signal(signal.SIGTERM)
    rc = proc.wait(timeout=120)
    load1 = os.getloadavg()
    served = json.loads((out / "service" / "results.json").read_text())
    rep = served.get("runtime") or {}
    res = {
        "config": cfg,
        "figures": figures,
        "reader_latency": sess.reader_latency(),
        "runtime": {
            k: rep.get(k)
            for k in (
                "session_s",
                "chunks",
                "late_chunks",
                "hurried_chunks",
                "dropped_frames",
                "budget_s",
                "gen_ms_median",
                "gen_ms_p95",
                "latency_median_s",
                "latency_p95_s",
            )
        },
        "budget": {k: v for k, v in (rep.get("budget") or {}).items() if k != "raises"},
        "chunk_timing": chunk_timing(
            served.get("chunk_log") or [], sess, (rep.get("barge_in") or {}).get("events") or []
        ),
        "service_exit": rc,
        "health_at_end": {k: health.get(k) for k in ("clients_departed", "clients_refused", "frames_sent")},
        "reader_frames": len(sess.rec.frames),
        "reader_ended": sess.rec.ended,
        "machine": {
            "cpus": os.cpu_count(),
            "loadavg_before": load0,
            "loadavg_after": load1,
            "loadavg_during": [round(v, 2) for _, v in sess.loads],
        },
    }
    res["warmups"] = warmup_runs(cfg, ckpt) if cfg["warmups"] else []
    res["reader_latency"].pop("series_note", None)
    (out / "results.json").write_text(json.dumps(res, indent=1, default=float))
    plot(out, sess, res)
    (out / "summary.md").write_text(summary_md(res))
    print(summary_md(res))
    return 0


if __name__ == "__main__":
    run_cli(main)
