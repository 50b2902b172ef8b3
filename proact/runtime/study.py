"""Recordings for the full-system user study (paper section 6.2): the same session played
by each system configuration, as skeleton videos with the session's audio, plus blank
rating sheets in the layout :mod:`proact.analysis.ratings` reads.

Configurations (the paper's ablation ladder, settings a-d of its user study):

- a ``speech_only``: the agent talks, the body holds the mean pose;
- b ``motion``: + the audio-driven motion generator (the Behavioral System alone, "w/o
  Cognitive System");
- c ``planner``: + the Behavior Planner on the uncompressed history, no Context Encoder
  (cognitive condition ``no_encoder``), gestures through the ControlNet;
- d ``full``: + the Context Encoder: the full system (cognitive condition ``full``).

c and d need a language model (``llm.model``, ``llm.base_url``: a real endpoint, the
loopback server of :mod:`proact.cognitive.llm.loopback`, or a cassette). Without one, the
rule-based heuristic plans for both as a stand-in: results.json then says so
(``cognitive_stand_in``) and c and d differ only by chance, since the heuristic has no
Context Encoder to remove. The videos carry the live motion lag: the runtime's measured
audio-to-motion delay is applied to the body, as a live audience would see it.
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
SETTING_LETTERS = dict(zip(CONFIGS, "abcd", strict=True))
# the paper's c) and d): the same planner with and without the Context Encoder
COGNITIVE_CONDITIONS = {"planner": "no_encoder", "full": "full"}


def study_cognitive(name: str, cognitive: str, llm: dict | None) -> tuple[str | None, bool]:
    """(cognitive condition, stand-in?) for configuration ``name``.

    ``cognitive="auto"`` uses the paper's condition when ``llm`` names a model and the
    heuristic stand-in otherwise; any other value is used as given (a stand-in unless it is
    the paper's condition for this setting).
    """
    want = COGNITIVE_CONDITIONS.get(name)
    if want is None:
        return None, False
    if cognitive == "auto":
        return (want, False) if (llm or {}).get("model") else ("heuristic", True)
    return cognitive, cognitive != want


def _rest_generator(gen: Any) -> Any:
    """The 'speech only' body: the generator's mean pose for every frame."""
    mean = np.asarray(gen.stats.motion_mean, np.float32)

    class Rest:
        intention = None
        new = gen.new
        features = gen.features
        checkpoint = gen.checkpoint
        # takes (and ignores) intentions: the plans it is shown route as for the other bodies
        has_controlnet = True

        def step(self, a: np.ndarray, u: np.ndarray) -> np.ndarray:
            return np.repeat(mean[None], len(a), axis=0)

        def set_intention(self, text: str | None) -> None:
            pass

        def reset(self) -> None:
            pass

    return Rest()


def _study_video(session: Any, fmt: Any, motion: np.ndarray, lag: int, path: Path, title: str) -> str:
    """The configuration's video with the session's audio, the body ``lag`` frames behind."""
    from proact.render import render_skeleton

    # observers see what a live audience would: the audio as it happens and the body
    # answering ``motion_latency_s`` later (held at its first pose until then)
    shown = np.concatenate([np.repeat(motion[:1], lag, axis=0), motion])
    audio = session.audio[:, : len(shown) * session.sr // 30]
    return str(
        render_skeleton(
            fmt.positions(shown),
            fmt.skeleton.parents,
            path,
            audio=audio,
            sr=session.sr,
            names=fmt.skeleton.names,
            title=title,
        )
    )


def record_study(
    session: Any,
    ckpt: str | None,
    controlnet: str | None,
    out_dir: str | Path,
    configs: list[str] | None = None,
    cognitive: str = "auto",
    llm: dict | None = None,
    steps: int = DEFAULT_FLOW_STEPS,
    seconds: float | None = None,
    seed: int = 0,
    render: bool = True,
    live_lag: bool = True,
) -> dict:
    from proact.inference import load_generator
    from proact.runtime.loop import DualSystemRuntime, RuntimeConfig
    from proact.runtime.sinks import LoggingVerbalSink, RecorderSink

    configs = list(configs or CONFIGS)
    unknown = [c for c in configs if c not in CONFIGS]
    if unknown:
        raise ConfigError(f"unknown study configuration(s) {unknown}; known: {', '.join(CONFIGS)}")
    if not ckpt:
        raise ConfigError("record-study needs ckpt=<backbone model.pt>")
    needs_cn = [c for c in configs if c in COGNITIVE_CONDITIONS]
    if needs_cn and not controlnet:
        raise ConfigError(f"configuration(s) {needs_cn} plan gestures: they need controlnet=<model.pt>")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res: dict[str, Any] = {"session": str(getattr(session, "path", None) or "synthetic"), "configs": {}}
    for name in configs:
        gen = load_generator(
            str(controlnet if name in COGNITIVE_CONDITIONS else ckpt), steps=steps, seed=seed
        )
        fmt = gen.motion_format
        if getattr(fmt, "kind", "") != "human_expmap":
            raise ConfigError("study videos render a human skeleton: use a human-format checkpoint")
        body = _rest_generator(gen) if name == "speech_only" else gen
        condition, stand_in = study_cognitive(name, cognitive, llm)
        cog = build_cognitive(condition, session.scenario, llm or {}) if condition else None
        rec, verbal = RecorderSink(), LoggingVerbalSink()
        rt = DualSystemRuntime(
            body,
            session,
            cognitive=cog,
            motion_sinks=[rec],
            verbal_sink=verbal,
            cfg=RuntimeConfig(clock="fast", max_seconds=seconds),
        )
        rep = rt.run()
        motion = rec.frames()
        np.save(out / f"{name}.npy", motion)
        lag = int(round(rep.motion_latency_s * 30)) if live_lag else 0
        video = (
            _study_video(session, fmt, motion, lag, out / f"{name}.mp4", name)
            if render and len(motion)
            else None
        )
        res["configs"][name] = {
            "setting": SETTING_LETTERS[name],
            "cognitive": condition,
            "cognitive_stand_in": stand_in,
            "lag_frames": lag,
            "lag_s": rep.motion_latency_s,
            "video": video,
            "frames": int(len(motion)),
            "plans_applied": rep.plans_applied,
            "verbal": [e.__dict__ for e in verbal.events],
            "runtime": rep.summary(),
        }
    res["cognitive_stand_in"] = any(c["cognitive_stand_in"] for c in res["configs"].values())
    _rating_sheets(out, configs)
    (out / "results.json").write_text(json.dumps(res, indent=1, default=float))
    return res


def _rating_sheets(out: Path, configs: list[str]) -> None:
    """Blank observer (pairwise -2..2) and participant (Likert 1..5) sheets."""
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
