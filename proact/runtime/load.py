"""The deployment check's real-time figures under machine load.

On the fast clock the runtime replays the real-time schedule from the *wall* time each
generator call took (:mod:`proact.runtime.loop`). On a shared machine another process's
load stretches some of those calls -- the thread was waiting for a core, not computing --
so the same model on the same machine passes or fails by the load of the moment.

:class:`CpuTimed` wraps the generator and records, per call, its wall time and the CPU time
of the calling thread (``time.thread_time``: the computation itself, which another
process's load does not change; torch runs one intra-op thread in the runtime,
``RuntimeConfig.torch_threads``). :func:`replay` recomputes the schedule's late chunks and
dropped frames from any list of chunk times with the runtime's own rules
(:class:`~proact.runtime.schedule.PlaybackSchedule`, the adaptive budget, chunks run back
to back: ``start_k = max(ready_k, end_{k-1})``, ``end_k = start_k + T_k``), and the budget
from the warm-up probes' times by :func:`~proact.runtime.schedule.budget_from_probes`.

The check's verdict on the fast clock uses the CPU-time replay (what this machine does with
a core to itself); the wall-time replay (what it did under the load measured) and the load
(``os.getloadavg`` before and after, the CPU count, the share of the calls' wall time the
thread computed) are reported beside it, with whether the verdict holds under that load. A
wall-clock check is what happened live: its figures cannot be separated from the load,
which the report states.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from proact.runtime.budget import runtime_budget
from proact.runtime.schedule import PlaybackSchedule, budget_from_probes


class CpuTimed:
    """A generator whose calls are timed in wall and thread CPU time, one list per ``reset``
    (warm-up variants, budget probes, the session)."""

    def __init__(self, gen: Any) -> None:
        self._gen = gen
        self.segments: list[list[tuple[float, float]]] = [[]]

    def step(self, audio_agent: Any, audio_user: Any) -> Any:
        c0, w0 = time.thread_time(), time.perf_counter()
        out = self._gen.step(audio_agent, audio_user)
        self.segments[-1].append((time.perf_counter() - w0, time.thread_time() - c0))
        return out

    def reset(self) -> None:
        self._gen.reset()
        self.segments.append([])

    def __getattr__(self, name: str) -> Any:
        return getattr(self._gen, name)


def replay(chunk_log: list[dict], times: list[float], budget_s: float, rt: Any) -> dict:
    """Late chunks and dropped frames of the fast clock's schedule with chunk ``k`` taking
    ``times[k]`` (``chunk_log`` gives each chunk's ready time; ``rt`` the runtime's settings)."""
    cfg = rt.cfg
    budget = runtime_budget(budget_s, rt.chunk_s, cfg, enabled=cfg.budget_adapt and cfg.budget_s is None)
    sched = PlaybackSchedule(cfg.chunk_frames, budget, measured=cfg.budget_s is None)
    prev_end, dropped = 0.0, 0
    for k, (c, t) in enumerate(zip(chunk_log, times, strict=True)):
        start = max(c["audio_ready"], prev_end)
        rec = sched.chunk_done(k, c["audio_ready"], start, start + t, t, None)
        dropped += sched.missed_frames(rec)
        prev_end = rec.gen_end
    return {"late_chunks": sched.late_chunks, "dropped_frames": int(dropped), "budget_s": float(budget_s)}


def real_time_under_load(runtime: Any, timed: CpuTimed, report: Any, load_before: tuple[float, ...]) -> dict:
    """The load the check ran under and its real-time figures replayed at wall and CPU time."""
    calls = timed.segments[-1][: len(report.chunk_log)]
    wall = [c["gen_s"] for c in report.chunk_log]  # the runtime's own stamps: its figures replay exactly
    cpu = [c for _, c in calls]
    timed_wall = sum(w for w, _ in calls)
    out: dict[str, Any] = {
        "cpus": os.cpu_count(),
        "loadavg_before": list(load_before),
        "loadavg_after": list(os.getloadavg()),
        "clock": report.clock,
        "cpu_share": float(sum(cpu) / timed_wall) if timed_wall > 0 else None,
        "torch_threads": runtime.cfg.torch_threads,
    }
    if report.clock != "fast" or len(calls) != len(report.chunk_log) or runtime.cfg.torch_threads != 1:
        out["cpu_replay"] = None
        return out
    budget = float(runtime.budget_s)
    if runtime.cfg.budget_s is None and len(timed.segments) >= 3:
        probes = [c for _, c in timed.segments[-2]][
            1:
        ]  # measure_budget's calls, the prefix-less first left out
        if probes:
            budget = budget_from_probes(
                probes, runtime.chunk_s, runtime.cfg.budget_margin, runtime.cfg.budget_floor_s
            )
    out["wall_replay"] = replay(report.chunk_log, wall, float(runtime.budget_s), runtime)
    out["cpu_replay"] = replay(report.chunk_log, cpu, budget, runtime)
    out["T_gen_ms"] = {
        "wall_median": float(np.median(wall) * 1e3),
        "wall_max": float(np.max(wall) * 1e3),
        "cpu_median": float(np.median(cpu) * 1e3),
        "cpu_max": float(np.max(cpu) * 1e3),
    }
    return out


def describe(load: dict, passed_cpu: bool, passed_wall: bool | None) -> str:
    """The report's sentence on the load and whether the real-time verdict holds under it."""
    la = f"load average {load['loadavg_before'][0]:.2f} -> {load['loadavg_after'][0]:.2f} on {load['cpus']} CPUs"
    share = (
        f", the generator thread computed {load['cpu_share']:.0%} of its calls' wall time"
        if load.get("cpu_share") is not None
        else ""
    )
    if load.get("cpu_replay") is None:
        return (
            f"Machine: {la}{share}. The real-time figures are what happened under this load "
            f"({load['clock']} clock); they are not separable from it."
        )
    w, c = load["wall_replay"], load["cpu_replay"]
    holds = "holds" if passed_wall is None or passed_wall == passed_cpu else "does NOT hold"
    return (
        f"Machine: {la}{share}. The real-time verdict is judged on the schedule replayed at each chunk's CPU "
        f"time ({c['late_chunks']} late chunks, {c['dropped_frames']} dropped frames, budget "
        f"{c['budget_s'] * 1e3:.0f} ms), which another process's load does not change; at the wall time the "
        f"chunks took under this load: {w['late_chunks']} late, {w['dropped_frames']} dropped. The verdict "
        f"{holds} under this load."
    )
