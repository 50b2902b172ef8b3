"""Where the stress BeatAlign of a backbone is lost: its motion beats against the stresses.

    .venv/bin/python experiments/table2_motion/recipe/beats.py model=<backbone model.pt> \\
        data=<data dir>/synthdyad out=<folder> [seed=0]

Streams every test clip once (the checkpoint's own sampling defaults, as ``eval motion``) and
compares its motion beats (:func:`proact.eval.metrics.motion_beats` on the upper body, the
beats ``beat_align_stress`` averages over) with the ground truth's, clip by clip:

* ``hits``: beats within ``near`` s of an agent stress. ``beat_align_stress`` is a mean over
  motion beats of ``exp(-d^2 / 2 sigma^2)``, so a beat far from every stress lowers it as much
  as a hit raises it.
* ``far``: beats more than ``far`` s from every stress, with their prominence (the speed
  envelope's rise within +-5 frames above the minimum, in units of the clip's mean speed)
  and their phase within the streaming chunk (a seam artefact piles them up at the ends).
* the mean speed envelope by chunk phase (1 = the clip mean), where a chunk seam shows.

Clips without agent stresses in the scored frames score 0 in ``beat_align_stress`` for every
row (the ground truth too); they are counted and left out of the per-beat figures here.
Writes ``beats.json`` and ``beats.md`` to ``out``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[3]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from proact.cli import parse_overrides, run_cli  # noqa: E402
from proact.core.constants import FPS  # noqa: E402
from proact.errors import ConfigError  # noqa: E402

DEFAULTS = {"model": None, "data": None, "out": None, "seed": 0, "near": 0.1, "far": 0.3, "order": 5}


def clip_beats(
    pos: np.ndarray, stresses: np.ndarray, upper: list[int], cfg: dict[str, Any]
) -> dict[str, Any]:
    """One clip's motion beats (T, J, 3) against its stresses (s): hits, far beats and their
    prominence and frame index."""
    from proact.eval.metrics import motion_beats, upper_speed_envelope

    beats = motion_beats(pos, joints=upper)
    env = upper_speed_envelope(pos, joints=upper)
    d = np.abs(beats[:, None] - stresses[None]).min(axis=1) if beats.size else np.zeros(0)
    frames = np.round(beats * FPS).astype(int)
    k = int(cfg["order"])
    prom = np.array([env[max(0, f - k) : f + k + 1].max() - env[f] for f in frames])
    far = d > float(cfg["far"])
    return {
        "beats": int(beats.size),
        "hits": int((d <= float(cfg["near"])).sum()),
        "far": int(far.sum()),
        "far_prominence": prom[far].tolist(),
        "far_frames": frames[far].tolist(),
    }


def phase_profile(pos: np.ndarray, upper: list[int], chunk: int) -> list[float]:
    """Mean speed envelope (N, T, J, 3) -> (chunk,) by frame phase within a chunk, after the first."""
    from proact.eval.metrics import upper_speed_envelope

    env = np.stack([upper_speed_envelope(p, joints=upper) for p in pos])[:, chunk:]
    env = env[:, : (env.shape[1] // chunk) * chunk].reshape(len(env), -1, chunk).mean(axis=(0, 1))
    return (env / env.mean()).round(3).tolist()


def summarise(per: list[dict[str, Any]], chunk: int) -> dict[str, Any]:
    far_p = np.concatenate([np.asarray(c["far_prominence"]) for c in per]) if per else np.zeros(0)
    far_f = (
        np.concatenate([np.asarray(c["far_frames"], int) % chunk for c in per]) if per else np.zeros(0, int)
    )
    return {
        "clips": len(per),
        "beats_per_clip": float(np.mean([c["beats"] for c in per])),
        "hits": int(sum(c["hits"] for c in per)),
        "far": int(sum(c["far"] for c in per)),
        "far_prominence_quartiles": np.percentile(far_p, [25, 50, 75]).round(3).tolist()
        if far_p.size
        else None,
        "far_by_phase": np.bincount(far_f, minlength=chunk).tolist(),
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    cfg = parse_overrides(sys.argv[1:] if argv is None else argv, DEFAULTS)
    if not cfg["model"] or not cfg["data"] or not cfg["out"]:
        raise ConfigError("usage: beats.py model=<backbone model.pt> data=<corpus folder> out=<folder>")
    from proact.eval.motion.corpus import generate_clips, load_corpus, load_gen
    from proact.eval.motion.scorers import AudioScorer
    from proact.eval.motion.settings import DEFAULTS as EVAL

    ecfg = {**EVAL, "data": cfg["data"], "ckpt": cfg["model"], "fgd_ae": None}
    corpus = load_corpus(cfg["data"], "data")
    scorer = AudioScorer(corpus, None, ecfg)
    gen = load_gen(cfg["model"], "model", "backbone", corpus, ecfg, int(ecfg["steps"]))
    motion = generate_clips(gen, corpus.audio_agent, corpus.audio_user, int(cfg["seed"]), desc="clips")
    pos, gt = scorer.positions(motion), scorer.gt_positions()
    if pos is None or gt is None:
        raise ConfigError(f"{cfg['data']}: the corpus' motion format has no skeleton (no joint positions)")
    gt = gt[:, : pos.shape[1]]
    t_end = pos.shape[1] / FPS
    rows: dict[str, list[dict[str, Any]]] = {"generated": [], "gt": []}
    no_stress = 0
    for i in range(len(pos)):
        st = scorer.stresses[i]
        st = np.zeros(0) if st is None else st[st < t_end]
        if st.size == 0:
            no_stress += 1
            continue
        rows["generated"].append(clip_beats(pos[i], st, scorer.upper, cfg))
        rows["gt"].append(clip_beats(gt[i], st, scorer.upper, cfg))
    result = {
        "model": str(cfg["model"]),
        "data": str(cfg["data"]),
        "seed": int(cfg["seed"]),
        "test_clips": int(len(pos)),
        "clips_without_stresses": no_stress,
        "near_s": float(cfg["near"]),
        "far_s": float(cfg["far"]),
        "sampling": {k: getattr(gen, k) for k in ("audio_guidance", "audio_guidance_until")},
        **{name: summarise(r, gen.new) for name, r in rows.items()},
        "speed_by_phase": {
            "generated": phase_profile(pos, scorer.upper, gen.new),
            "gt": phase_profile(gt, scorer.upper, gen.new),
        },
    }
    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    (out / "beats.json").write_text(json.dumps(result, indent=1))
    (out / "beats.md").write_text(report(result))
    print(report(result))
    return result


def report(r: dict[str, Any]) -> str:
    g, t = r["generated"], r["gt"]
    lines = [
        f"# Motion beats against the agent's stresses ({r['clips_without_stresses']} of {r['test_clips']} "
        f"test clips have no stress and are left out; sampling seed {r['seed']})",
        "",
        "| | generated | ground truth |",
        "|---|---|---|",
        f"| motion beats per clip | {g['beats_per_clip']:.1f} | {t['beats_per_clip']:.1f} |",
        f"| beats within {r['near_s']} s of a stress | {g['hits']} | {t['hits']} |",
        f"| beats more than {r['far_s']} s from every stress | {g['far']} | {t['far']} |",
        f"| their prominence, quartiles (x clip mean speed) | {g['far_prominence_quartiles']} | "
        f"{t['far_prominence_quartiles']} |",
        "",
        "Far beats by frame phase within the streaming chunk (generated): " + str(g["far_by_phase"]),
        "",
        "Mean speed by chunk phase (1 = clip mean), generated: " + str(r["speed_by_phase"]["generated"]),
        "",
        "ground truth: " + str(r["speed_by_phase"]["gt"]),
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    run_cli(main)
