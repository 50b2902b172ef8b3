"""Benchmark harness: ``python -m proact.eval speed suite=NAME [key=value ...]``.

A suite is a module ``proact.eval.speed_<name>`` with ``DEFAULTS`` (its config keys) and
``run(cfg: dict, timer: Timer) -> dict``. The dict it returns holds ``rows`` (list of flat
dicts, one table row each), optionally ``columns`` (which row keys the table shows) and
``summary`` (flat dict), ``notes`` (list of sentences for the report) plus anything else worth keeping in results.json. The harness
limits threads, describes the machine, and writes ``results.json`` and ``REPORT.md`` into
``outputs/speed/<suite>/`` (or ``out_dir=...``).

Harness keys (any suite): ``out_dir``, ``threads`` (default 1: every figure is per core),
``progress`` (tqdm bars, default true). Values are typed by :func:`proact.cli.parse_overrides`
(every CLI's parser), so ``repeats=3``, ``rates=[48000,16000]``, ``progress=false`` work as
expected, and checked against the suite's defaults (:func:`proact.cli.typed`: ``repeats=x``
is refused). A suite's defaults live in ``configs/eval/speed_<name>.yaml`` where one exists.
"""

from __future__ import annotations

import datetime as _dt
import importlib
import importlib.util
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from proact.cli import parse_overrides, typed
from proact.errors import ConfigError

SUITES: dict[str, str] = {
    "features": "proact.eval.speed_features",
    "generator": "proact.eval.speed_generator",
    "retarget": "proact.eval.speed_retarget",
    "cognitive": "proact.eval.speed_cognitive",
}
HARNESS_KEYS = {"suite": None, "out_dir": None, "threads": 1, "progress": True}
_LIBS = ("numpy", "scipy", "librosa", "numba", "torch", "lightning", "mujoco", "mink", "openai")
_thread_limiter: Any = None  # kept alive: threadpoolctl limits last as long as the object


def limit_threads(n: int = 1) -> dict[str, Any]:
    """Cap BLAS/OpenMP, numba and (if imported) torch threads at ``n``; returns what was set.

    Suites that import torch themselves call this again afterwards.
    """
    global _thread_limiter
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(n)
    if "numba" not in sys.modules:
        # once numba has launched its thread pool, a changed NUMBA_NUM_THREADS makes its next
        # config reload raise ("Cannot set NUMBA_NUM_THREADS"); set_num_threads below covers that case
        os.environ["NUMBA_NUM_THREADS"] = str(n)
    done: dict[str, Any] = {"requested": n}
    try:
        from threadpoolctl import threadpool_limits

        _thread_limiter = threadpool_limits(n)
        done["blas"] = n
    except ImportError:
        done["blas"] = "threadpoolctl missing: BLAS threads not limited"
    if "numba" in sys.modules or _importable("numba"):
        try:
            import numba

            numba.set_num_threads(min(n, int(getattr(numba.config, "NUMBA_NUM_THREADS", n))))
            done["numba"] = numba.get_num_threads()
        except Exception as exc:  # numba's thread layer may refuse after start-up
            done["numba"] = f"not set: {exc}"
    if "torch" in sys.modules:
        torch = sys.modules["torch"]
        torch.set_num_threads(n)
        done["torch"] = torch.get_num_threads()
    return done


def _importable(name: str) -> bool:
    return importlib.util.find_spec(name) is not None


def machine_info() -> dict[str, Any]:
    """CPU model, cores, load, thread settings and library versions of this run."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    info: dict[str, Any] = {
        "cpu_model": cpu,
        "logical_cores": os.cpu_count(),
        "usable_cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "load_average_1m": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "libraries": {},
    }
    for lib in _LIBS:
        try:
            info["libraries"][lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            pass
    if "torch" in sys.modules:
        torch = sys.modules["torch"]
        info["torch_threads"] = torch.get_num_threads()
        info["cuda"] = torch.cuda.get_device_name(0) if torch.cuda.is_available() else None
    if "numba" in sys.modules:
        info["numba_threads"] = sys.modules["numba"].get_num_threads()
    try:
        from threadpoolctl import threadpool_info

        info["blas_threads"] = sorted({p.get("num_threads") for p in threadpool_info()})
    except ImportError:
        pass
    return info


def median_time(
    fn: Callable[[], Any], repeats: int = 5, warmup: int = 1, *, label: str = "", progress: bool = False
) -> dict[str, Any]:
    """Run ``fn`` ``warmup`` times untimed, then ``repeats`` times timed.

    Returns the medians and every sample of wall-clock (perf_counter) and process CPU
    time (process_time, which on a shared machine excludes time other processes held the
    core).
    """
    if repeats < 1 or warmup < 0:
        raise ConfigError(f"repeats={repeats} must be >= 1 and warmup={warmup} >= 0")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=warmup + repeats, desc=label or "timing", leave=False, file=sys.stderr)
    for _ in range(warmup):
        fn()
        if bar is not None:
            bar.update()
    wall, cpu = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
        if bar is not None:
            bar.update()
    if bar is not None:
        bar.close()
    return {
        "label": label,
        "repeats": repeats,
        "warmup": warmup,
        "median_s": statistics.median(wall),
        "median_cpu_s": statistics.median(cpu),
        "samples_s": wall,
        "samples_cpu_s": cpu,
    }


class Timer:
    """What a suite gets: ``median_time`` with the run's progress setting, and a log of
    every measurement it made (saved in results.json)."""

    def __init__(self, progress: bool = True, threads: int = 1) -> None:
        self.progress = progress
        self.threads = threads
        self.records: list[dict[str, Any]] = []

    def median_time(
        self, fn: Callable[[], Any], repeats: int = 5, warmup: int = 1, label: str = ""
    ) -> dict[str, Any]:
        rec = median_time(fn, repeats, warmup, label=label, progress=self.progress)
        self.records.append(rec)
        return rec

    def limit_threads(self) -> dict[str, Any]:
        return limit_threads(self.threads)


def available_suites() -> list[str]:
    """Registered suites whose module exists in this checkout."""
    return [name for name, mod in SUITES.items() if _importable(mod)]


def load_suite(name: str) -> Any:
    if name not in SUITES:
        raise ConfigError(f"unknown speed suite {name!r}; available: {', '.join(available_suites())}")
    mod = SUITES[name]
    if not _importable(mod):
        raise ConfigError(
            f"speed suite {name!r} ({mod}) is not implemented yet; available: {', '.join(available_suites())}"
        )
    return importlib.import_module(mod)


def run_suite(name: str, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run suite ``name`` with ``overrides`` (suite and harness keys); write and return results."""
    overrides = dict(overrides or {})
    overrides.pop("suite", None)
    module = load_suite(name)
    defaults: dict[str, Any] = dict(getattr(module, "DEFAULTS", {}))
    harness = {k: overrides.pop(k, v) for k, v in HARNESS_KEYS.items() if k != "suite"}
    if defaults:
        unknown = sorted(set(overrides) - set(defaults))
        if unknown:
            raise ConfigError(
                f"suite {name!r}: unknown key(s) {', '.join(unknown)}; "
                f"known: {', '.join(sorted(defaults) + sorted(harness))}"
            )
    # typed by the suite's YAML defaults as every command's overrides are (a suite without
    # defaults takes its keys as given)
    cfg = typed(defaults, overrides) if defaults else overrides
    threads = int(harness["threads"])
    if threads < 1:
        raise ConfigError(f"threads={threads} must be >= 1")
    out_dir = Path(harness["out_dir"] or Path("outputs") / "speed" / name)
    threads_set = limit_threads(threads)
    timer = Timer(progress=bool(harness["progress"]), threads=threads)
    started = _dt.datetime.now(_dt.timezone.utc)
    result = module.run(cfg, timer)
    if not isinstance(result, dict) or "rows" not in result:
        raise ConfigError(f"suite {name!r} returned no 'rows' (got {type(result).__name__})")
    doc = {
        "suite": name,
        "started_utc": started.isoformat(timespec="seconds"),
        "elapsed_s": round((_dt.datetime.now(_dt.timezone.utc) - started).total_seconds(), 3),
        "config": cfg,
        "threads": threads_set,
        "machine": machine_info(),
        "result": result,
        "measurements": timer.records,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "results.json").write_text(json.dumps(doc, indent=2, default=_jsonable) + "\n")
    (out_dir / "REPORT.md").write_text(render_report(doc))
    doc["out_dir"] = str(out_dir)
    return doc


def _jsonable(x: Any) -> Any:
    if hasattr(x, "tolist"):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    return repr(x)


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) < 1e5 else f"{v:.3e}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_fmt(x) for x in v)
    return str(v).replace("|", "\\|")


def _table(rows: list[dict[str, Any]], columns: Sequence[str] | None = None) -> str:
    if not rows:
        return "(no rows)\n"
    cols = list(columns or [k for k in rows[0] if not isinstance(rows[0][k], (list, dict))])
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(_fmt(r.get(c, "")) for c in cols) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def render_report(doc: dict[str, Any]) -> str:
    res, m = doc["result"], doc["machine"]
    out = [
        f"# Speed: {doc['suite']}\n",
        f"Run {doc['started_utc']} ({doc['elapsed_s']} s). Threads: {_fmt(doc['threads'])}.\n",
        "## Results\n",
        _table(res["rows"], res.get("columns")),
    ]
    if res.get("summary"):
        out += ["\n## Summary\n"] + [f"- {k}: {_fmt(v)}" for k, v in res["summary"].items()] + [""]
    if res.get("notes"):
        out += [""] + [f"> {n}" for n in res["notes"]] + [""]
    for key, val in res.items():
        if key in ("rows", "columns", "summary", "notes"):
            continue
        if isinstance(val, dict) and val and all(isinstance(v, dict) for v in val.values()):
            out += [f"\n## {key}\n", _table([{"": k, **v} for k, v in val.items()])]
    libs = ", ".join(f"{k} {v}" for k, v in m.get("libraries", {}).items())
    out += [
        "\n## Machine\n",
        f"- CPU: {m['cpu_model']} ({m['logical_cores']} logical cores, {m['usable_cores']} usable, "
        f"load average {m.get('load_average_1m')} at the end of the run)",
        f"- Python {m['python']} on {m['platform']}",
        f"- {libs}",
        "",
    ]
    out += ["\n## Config\n", "```json", json.dumps(doc["config"], indent=2, default=_jsonable), "```", ""]
    return "\n".join(out)


USAGE = """usage: python -m proact.eval speed suite=NAME [key=value ...]

suites: {suites}
harness keys: out_dir=PATH threads=1 progress=true; other keys override the suite's DEFAULTS.
"""


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(USAGE.format(suites=", ".join(available_suites())))
        return 0
    overrides = parse_overrides(args)
    if "suite" not in overrides:
        raise ConfigError(f"missing suite=NAME; available: {', '.join(available_suites())}")
    doc = run_suite(str(overrides["suite"]), overrides)
    print((Path(doc["out_dir"]) / "REPORT.md").read_text())
    print(f"wrote {doc['out_dir']}/results.json and REPORT.md")
    return 0
