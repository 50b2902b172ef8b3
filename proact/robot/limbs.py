"""The limb-direction check: does each robot limb point where the human's does?

For the upper arm, forearm, thigh and shin of both sides, the angle between the human
bone direction and the robot bone direction, each in its own pelvis frame (the human's
from the source pelvis joint's world rotation after the axis change, the robot's from its
pelvis body; with ``limb_frame="heading"`` only their yaw), per frame. The trunk is not a limb here: the 23-DoF G1 has waist yaw only, so a bending
speaker is a trunk the robot cannot copy, not a retargeting error. A wrong up axis is
caught by :func:`proact.robot.rest.axes_problems` instead.

    errs = limb_direction_errors(human_dirs, robot_dirs)   # name -> (T,) degrees
    verdict = summarize_limb_errors(errs, threshold_deg=25.0)

A bone is the segment between two mapped G1 frames (:data:`LIMBS`), so the human side is
the segment between the source joints those frames read. Limbs whose frames are not
mapped are "not measured"; a summary with nothing measured, or with a non-finite angle,
FAILS: a check that measured nothing cannot pass.
"""

from __future__ import annotations

from typing import Any

import numpy as np

LIMBS: dict[str, tuple[str, str]] = {
    **{f"{s}_upper_arm": (f"{s}_shoulder_roll_link", f"{s}_elbow_link") for s in ("left", "right")},
    **{f"{s}_forearm": (f"{s}_elbow_link", f"{s}_palm") for s in ("left", "right")},
    **{f"{s}_thigh": (f"{s}_hip_roll_link", f"{s}_knee_link") for s in ("left", "right")},
    **{f"{s}_shin": (f"{s}_knee_link", f"{s}_ankle_roll_link") for s in ("left", "right")},
}
DEFAULT_THRESHOLD_DEG = 25.0


def limb_pairs(frame_names: list[str]) -> dict[str, tuple[int, int]]:
    """Limb name -> (proximal, distal) indices into ``frame_names``, for mapped limbs."""
    k = {f: i for i, f in enumerate(frame_names)}
    return {n: (k[a], k[b]) for n, (a, b) in LIMBS.items() if a in k and b in k}


def bone_directions(pos: np.ndarray, pairs: dict[str, tuple[int, int]]) -> dict[str, np.ndarray]:
    """Unit directions (T,3) per limb from frame positions (T,K,3) (or (K,3): one frame)."""
    p = np.asarray(pos, dtype=np.float64)
    one = p.ndim == 2
    p = p[None] if one else p
    out = {}
    for n, (a, b) in pairs.items():
        d = p[:, b] - p[:, a]
        d = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
        out[n] = d[0] if one else d
    return out


def limb_direction_errors(
    human: dict[str, np.ndarray], robot: dict[str, np.ndarray]
) -> dict[str, np.ndarray]:
    """Per limb in both dicts: angle (T,) in degrees between unit directions (T,3)."""
    out = {}
    for n in human:
        if n in robot:
            h, r = np.atleast_2d(human[n]), np.atleast_2d(robot[n])
            c = np.clip(np.sum(h * r, axis=-1), -1.0, 1.0)
            out[n] = np.degrees(np.arccos(c))
    return out


def summarize_limb_errors(
    errors: dict[str, np.ndarray], threshold_deg: float = DEFAULT_THRESHOLD_DEG, expected: list[str] | None = None,
) -> dict[str, Any]:  # fmt: skip
    """p95/mean/max per limb, the verdict and why.

    ``expected``: the limbs that should be measured (default: every :data:`LIMBS` entry);
    those absent are listed under ``not_measured`` (a map without legs). FAIL when any
    measured limb's p95 exceeds ``threshold_deg``, when a limb has no frames or a
    non-finite angle, or when nothing was measured."""
    per: dict[str, dict[str, float]] = {}
    failures: list[str] = []
    for n, e in errors.items():
        e = np.asarray(e, dtype=np.float64)
        if e.size == 0:
            failures.append(f"{n}: no frames")
            continue
        if not np.isfinite(e).all():
            failures.append(f"{n}: non-finite angle")
            continue
        p95 = float(np.percentile(e, 95))
        per[n] = {
            "p95_deg": p95,
            "mean_deg": float(e.mean()),
            "max_deg": float(e.max()),
            "frames": int(e.size),
        }
        if p95 > threshold_deg:
            failures.append(f"{n}: p95 {p95:.1f} deg > {threshold_deg:g}")
    want = list(LIMBS) if expected is None else list(expected)
    not_measured = [n for n in want if n not in errors]
    if not per and not failures:
        failures.append("no limb measured")
    return {
        "threshold_deg": float(threshold_deg), "limbs": per, "not_measured": not_measured,
        "worst_p95_deg": max((v["p95_deg"] for v in per.values()), default=float("nan")),
        "failures": failures, "verdict": "FAIL" if failures else "PASS",
    }  # fmt: skip
