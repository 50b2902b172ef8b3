"""Speed suite ``cognitive``: bounded context and encoder/planner concurrency.

    python -m proact.eval speed suite=cognitive [session_minutes=60 latencies=[[0.3,0.5]] ...]

Everything runs against the real loopback OpenAI-compatible server
(:mod:`proact.cognitive.llm.loopback`) through the real openai SDK; no model is needed.

(a) Bounded context. A synthetic ``session_minutes`` session (fixed-length turns every
    ``turn_every_s`` s, 1 fps captions) is replayed on the virtual clock with a fixed
    ``token_cycle_s`` cycle for ``full`` and ``no_encoder``. The server's model is the
    worst case for the memory bound (it appends to every memory field each cycle, see
    ``growing_memory_responder``). Prompt tokens per cycle come from the server's usage
    (o200k BPE tokens via bpe-openai when installed, else whitespace words; plus a fixed
    count per image) and are compared at
    minute 5 and minute 60 (target: full within 5 %, no_encoder growing). Plotted to
    ``plot_path``.
(b) Concurrency. For each ``[encoder_s, planner_s]`` pair in ``latencies`` the server
    delays its answers by that much; ``cycles`` cycles (after ``warmup``) of the full
    system are timed on the wall clock, concurrent (asyncio.gather) and, as the baseline,
    sequential. Reported: cycle wall time, its ratio to the slower call's measured
    latency (target <= 1.1) and to the injected latency, and the harness overhead
    (cycle wall - slower call latency; target <= 5 ms).
(c) Harness cost without any network: the same cycles replayed from a cassette recorded in
    (b); the cycle wall time is then pure harness work (prompt building, validation,
    policy, records).
"""

from __future__ import annotations

import asyncio
import importlib.util
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from proact.cli import load_defaults
from proact.cognitive.llm import make_backend
from proact.cognitive.llm.cassette import Cassette
from proact.cognitive.llm.loopback import LLMTestServer, LoopbackProcess, growing_memory_responder
from proact.cognitive.synthetic import long_session
from proact.cognitive.system import CognitiveSystem, SystemConfig
from proact.errors import ConfigError

DEFAULTS: dict[str, Any] = load_defaults("eval/speed_cognitive")
"""The suite's defaults, from ``configs/eval/speed_cognitive.yaml``."""
_KEY_ENV = "PROACT_SPEED_LOOPBACK_KEY"


def _backend(url: str):
    return make_backend(
        {
            "kind": "openai",
            "model": "loopback",
            "base_url": url,
            "api_key_env": _KEY_ENV,
            "timeout_s": 30.0,
            "max_retries": 0,
        }
    )


async def _collect(system, turns, frames, duration):
    return [r async for r in system.run_timeline(turns, frames, duration)]


def _tokens_over_session(cfg: dict[str, Any], progress: bool) -> dict[str, Any]:
    minutes = float(cfg["session_minutes"])
    turns, frames = long_session(minutes, float(cfg["turn_every_s"]), int(cfg["words_per_turn"]))
    out: dict[str, Any] = {}
    with LLMTestServer(responder=growing_memory_responder, tokenizer=cfg["_tokenizer"]) as srv:
        for cond in ("full", "no_encoder"):
            system = CognitiveSystem(
                SystemConfig(condition=cond, cycle_s=float(cfg["token_cycle_s"])), _backend(srv.url)
            )
            recs = asyncio.run(_collect(system, turns, frames, minutes * 60.0))
            out[cond] = [(r.t_start / 60.0, r.prompt_tokens, r.prompt_chars) for r in recs]
    return out


def _at(series: list[tuple[float, int, int]], minute: float) -> tuple[float, int, int]:
    return min(series, key=lambda x: abs(x[0] - minute))


def _plot(series: dict[str, Any], path: Path) -> str | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig, ax = plt.subplots(figsize=(7, 4))
    for cond, pts in series.items():
        ax.plot([p[0] for p in pts], [p[1] for p in pts], label=cond)
    ax.set_xlabel("session time (min)")
    ax.set_ylabel("prompt tokens per cycle (loopback count)")
    ax.set_title("Prompt size per cycle: full (memory bank) vs w/o context encoder")
    ax.axvline(5, color="grey", lw=0.5, ls="--")
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return str(path)


def _concurrency(
    cfg: dict[str, Any], enc_s: float, plan_s: float, concurrent: bool, cassette_path: Path | None
):
    turns, frames = long_session(5.0, float(cfg["turn_every_s"]), int(cfg["words_per_turn"]))
    n = int(cfg["cycles"]) + int(cfg["warmup"])
    cpu: list[float] = []
    # the server runs in its own process so that it shares neither the GIL nor the CPU-time
    # counter with the client being timed
    with LoopbackProcess(latency={"memory_bank": enc_s, "behavior_plan": plan_s}) as srv:
        inner = _backend(srv.url)
        backend = Cassette(cassette_path, "record", inner=inner) if cassette_path else inner
        system = CognitiveSystem(SystemConfig(condition="full", concurrent=concurrent), backend)

        async def go():
            recs, now = [], 0.0
            for _ in range(n):
                c0 = time.process_time()
                r = await system.cycle(now, turns, frames)
                cpu.append(time.process_time() - c0)
                recs.append(r)
                now = r.t_end
            return recs

        recs = asyncio.run(go())
    w = int(cfg["warmup"])
    return recs[w:], inner, cpu[w:]


def _replay(cfg: dict[str, Any], cassette_path: Path, inner) -> list[Any]:
    turns, frames = long_session(5.0, float(cfg["turn_every_s"]), int(cfg["words_per_turn"]))
    cas = Cassette(cassette_path, "strict", model=inner.model, base_url=inner.base_url)
    system = CognitiveSystem(SystemConfig(condition="full"), cas)
    n = int(cfg["cycles"]) + int(cfg["warmup"])

    async def go():
        recs, now = [], 0.0
        for _ in range(n):
            r = await system.cycle(now, turns, frames)
            recs.append(r)
            now = r.t_end
        return recs

    return asyncio.run(go())[int(cfg["warmup"]) :]


def _concurrency_rows(cfg: dict[str, Any], pairs: list[tuple[float, ...]]) -> list[dict[str, Any]]:
    """(b) concurrency and (c) harness cost: one row per injected (encoder_s, planner_s) pair."""
    conc_rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, (enc_s, plan_s) in enumerate(pairs):
            row: dict[str, Any] = {"measure": "cycle time", "encoder_s": enc_s, "planner_s": plan_s}
            for concurrent in (True, False):
                cas = Path(tmp) / f"c{i}.json" if concurrent else None
                recs, inner, cpu = _concurrency(cfg, enc_s, plan_s, concurrent, cas)
                walls = [r.wall_s for r in recs]
                slower = [max(r.latency_s["encoder"], r.latency_s["planner"]) for r in recs]
                tag = "concurrent" if concurrent else "sequential"
                row[f"{tag}_cycle_s"] = round(statistics.median(walls), 4)
                if cas is not None:  # only the concurrent run records a cassette
                    row["slower_call_s"] = round(statistics.median(slower), 4)
                    row["ratio_to_slower_call"] = round(
                        statistics.median(w / s for w, s in zip(walls, slower, strict=True)), 4
                    )
                    row["ratio_to_injected"] = round(statistics.median(walls) / max(enc_s, plan_s, 1e-9), 4)
                    row["harness_overhead_ms"] = round(
                        1000 * statistics.median(w - s for w, s in zip(walls, slower, strict=True)), 2
                    )
                    row["client_cpu_ms_per_cycle"] = round(1000 * statistics.median(cpu), 2)
                    replayed = _replay(cfg, cas, inner)
                    row["replay_cycle_ms"] = round(1000 * statistics.median(r.wall_s for r in replayed), 2)
            row["speedup_vs_sequential"] = round(row["sequential_cycle_s"] / row["concurrent_cycle_s"], 3)
            conc_rows.append(row)
    return conc_rows


def _summary(
    ctx_rows: list[dict[str, Any]],
    conc_rows: list[dict[str, Any]],
    end: float,
    load0: float,
    plot: Any,
    tok: str,
) -> dict[str, Any]:
    """The suite's headline figures and targets."""
    full = next(r for r in ctx_rows if r["condition"] == "full")
    noenc = next(r for r in ctx_rows if r["condition"] == "no_encoder")
    return {
        "full_tokens_change_pct_5_to_end": full["change_pct"],
        "no_encoder_tokens_growth_x": round(noenc[f"minute_{end:g}"] / max(noenc["minute_5"], 1), 2),
        "bounded_context_target_met (|full change| <= 5 %)": abs(full["change_pct"]) <= 5.0,
        "worst_ratio_to_slower_call": max(r["ratio_to_slower_call"] for r in conc_rows),
        "concurrency_target_met (<= 1.1)": all(r["ratio_to_slower_call"] <= 1.1 for r in conc_rows),
        # wall - slower call: includes the HTTP client's work for the other call and the
        # event loop's scheduling, which on a loaded machine dominate
        "worst_overhead_over_slower_call_ms": max(r["harness_overhead_ms"] for r in conc_rows),
        "overhead_over_slower_call_target_met (<= 5 ms)": all(
            r["harness_overhead_ms"] <= 5.0 for r in conc_rows
        ),
        # the harness alone: prompt building, validation, policy and records, no network
        "median_harness_only_cycle_ms (cassette replay)": statistics.median(
            r["replay_cycle_ms"] for r in conc_rows
        ),
        "harness_only_target_met (<= 5 ms)": statistics.median(r["replay_cycle_ms"] for r in conc_rows)
        <= 5.0,
        "client_cpu_ms_per_cycle (2 HTTP calls + harness)": statistics.median(
            r["client_cpu_ms_per_cycle"] for r in conc_rows
        ),
        "load_average_1m_at_start": round(load0, 2),
        "plot": plot,
        "token_count": (
            f"loopback server usage: {tok} BPE tokens"
            if tok != "words"
            else "loopback server usage: whitespace words (tokenizer-free proxy)"
        )
        + " of every text part + 85 per image",
    }


def run(cfg: dict[str, Any], timer: Any) -> dict[str, Any]:
    pairs = [tuple(map(float, p)) for p in cfg["latencies"]]
    if not pairs or any(len(p) != 2 or min(p) < 0 for p in pairs):
        raise ConfigError(
            f"latencies must be a list of [encoder_s, planner_s] pairs >= 0, got {cfg['latencies']}"
        )
    if float(cfg["session_minutes"]) < 6:
        raise ConfigError("session_minutes must be >= 6 to compare minute 5 with the end")
    os.environ.setdefault(_KEY_ENV, "loopback-not-a-secret")
    progress = bool(getattr(timer, "progress", False))
    tok = str(cfg["tokenizer"])
    if tok == "auto":
        tok = "o200k_base" if importlib.util.find_spec("bpe_openai") else "words"
    cfg = {**cfg, "_tokenizer": tok}

    load0 = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    # (a) bounded context
    series = _tokens_over_session(cfg, progress)
    end = float(cfg["session_minutes"])
    ctx_rows: list[dict[str, Any]] = []
    for cond, pts in series.items():
        a, b = _at(pts, 5.0), _at(pts, end)
        ctx_rows.append(
            {
                "measure": "prompt tokens/cycle",
                "condition": cond,
                "minute_5": a[1],
                f"minute_{end:g}": b[1],
                "change_pct": round(100.0 * (b[1] - a[1]) / a[1], 2) if a[1] else None,
                "chars_minute_5": a[2],
                f"chars_minute_{end:g}": b[2],
                "cycles": len(pts),
            }
        )
    plot = _plot(series, Path(cfg["plot_path"]))

    # (b) concurrency and (c) harness cost
    conc_rows = _concurrency_rows(cfg, pairs)
    summary = _summary(ctx_rows, conc_rows, end, load0, plot, tok)
    return {
        "rows": conc_rows,
        "bounded_context": {
            r["condition"]: {k: v for k, v in r.items() if k not in ("measure", "condition")}
            for r in ctx_rows
        },
        "concurrency": {
            f"{r['encoder_s']:g}/{r['planner_s']:g} s": {k: v for k, v in r.items() if k not in ("measure",)}
            for r in conc_rows
        },
        "summary": summary,
        "series": {k: [[round(m, 3), t, c] for m, t, c in v] for k, v in series.items()},
    }
