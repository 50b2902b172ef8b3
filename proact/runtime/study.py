"""Recordings for the full-system user study (paper section 6.2): the same session played
by each system configuration, as skeleton videos with the session's audio, plus blank
rating sheets in the layout :mod:`proact.analysis.ratings` reads.

Configurations (the paper's ablation ladder):

- ``speech_only``: the agent talks, the body holds the mean pose;
- ``motion``: + the audio-driven motion generator;
- ``planner``: + the Cognitive System's dialogue and locomotion channels (no gesture
  intentions: the generator has no ControlNet);
- ``full``: + gesture intentions through the ControlNet.
"""

from __future__ import annotations

import csv
import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np

from proact.core.constants import DEFAULT_FLOW_STEPS
from proact.errors import ConfigError
from proact.runtime.factories import build_cognitive

CONFIGS = ("speech_only", "motion", "planner", "full")


def _rest_generator(gen: Any) -> Any:
    """The 'speech only' body: the generator's mean pose for every frame."""
    mean = np.asarray(gen.stats.motion_mean, np.float32)

    class Rest:
        intention = None

        def step(self, a: np.ndarray, u: np.ndarray) -> np.ndarray:
            return np.repeat(mean[None], len(a), axis=0)

        def set_intention(self, text: str | None) -> None:
            pass

    return Rest()


def record_study(session: Any, ckpt: str | None, controlnet: str | None, out_dir: str | Path,
                 configs: list[str] | None = None, cognitive: str = "heuristic", llm: dict | None = None,
                 steps: int = DEFAULT_FLOW_STEPS, seconds: float | None = None, seed: int = 0, render: bool = True,
                 live_lag: bool = True) -> dict:
    from proact.inference import load_generator
    from proact.runtime.loop import DualSystemRuntime, RuntimeConfig
    from proact.runtime.sinks import LoggingVerbalSink, RecorderSink

    configs = list(configs or CONFIGS)
    unknown = [c for c in configs if c not in CONFIGS]
    if unknown:
        raise ConfigError(f"unknown study configuration(s) {unknown}; known: {', '.join(CONFIGS)}")
    if not ckpt:
        raise ConfigError("record-study needs ckpt=<backbone model.pt>")
    if "full" in configs and not controlnet:
        raise ConfigError("the 'full' configuration needs controlnet=<model.pt>")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res: dict[str, Any] = {"session": str(getattr(session, "path", None) or "synthetic"), "configs": {}}
    for name in configs:
        gen = load_generator(str(controlnet if name == "full" else ckpt), steps=steps, seed=seed)
        fmt = gen.motion_format
        if getattr(fmt, "kind", "") != "human_expmap":
            raise ConfigError("study videos render a human skeleton: use a human-format checkpoint")
        body = _rest_generator(gen) if name == "speech_only" else gen
        cog = build_cognitive(cognitive, session.scenario, llm or {}) if name in ("planner", "full") else None
        rec, verbal = RecorderSink(), LoggingVerbalSink()
        rt = DualSystemRuntime(body, session, cognitive=cog, motion_sinks=[rec], verbal_sink=verbal,
                               cfg=RuntimeConfig(clock="fast", max_seconds=seconds,
                                                 channels=("dialogue", "locomotion") if name == "planner"
                                                 else ("gesture", "dialogue", "locomotion")))
        rep = rt.run()
        motion = rec.frames()
        np.save(out / f"{name}.npy", motion)
        video = None
        if render and len(motion):
            from proact.render import render_skeleton

            # observers see what a live audience would: the audio as it happens and the body
            # answering ``motion_latency_s`` later (held at its first pose until then)
            lag = int(round(rep.motion_latency_s * 30)) if live_lag else 0
            shown = np.concatenate([np.repeat(motion[:1], lag, axis=0), motion])
            audio = session.audio[:, : len(shown) * session.sr // 30]
            video = str(render_skeleton(fmt.positions(shown), fmt.skeleton.parents, out / f"{name}.mp4",
                                        audio=audio, sr=session.sr, names=fmt.skeleton.names, title=name))
        res["configs"][name] = {"video": video, "frames": int(len(motion)), "plans_applied": rep.plans_applied,
                                "verbal": [e.__dict__ for e in verbal.events], "runtime": rep.summary()}
    _rating_sheets(out, configs)
    (out / "results.json").write_text(json.dumps(res, indent=1, default=float))
    return res


def _rating_sheets(out: Path, configs: list[str]) -> None:
    """Blank observer (pairwise -2..2) and participant (Likert 1..7) sheets."""
    from proact.analysis.ratings import LIKERT_COLUMNS, PAIRWISE_COLUMNS

    with (out / "observer_pairwise_sheet.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(PAIRWISE_COLUMNS)
        for a, b in itertools.combinations(configs, 2):
            for q in ("naturalness", "engagement", "responsiveness"):
                w.writerow(["<observer id>", q, a, b, ""])
    with (out / "participant_likert_sheet.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(LIKERT_COLUMNS)
        for c in configs:
            for item in ("active_agency", "perceived_presence"):
                w.writerow(["<participant id>", item, c, ""])
