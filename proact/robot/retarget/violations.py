"""The joint check of a G1 motion, measured on its output angles: one function for the
retarget report, the retarget speed suite and the deployment check.

Nothing here reads a solver setting: a retargeter run with ``velocity_limits=false`` is
counted against the same operating limits as one run with every bound on. The thresholds
live in ``configs/robot/joint_check.yaml``. With angles ``q`` (T,23) at ``fps``:

- range: joint-frames with ``q < q_lower - tol`` or ``q > q_upper + tol``;
- velocity: joint-steps with ``|q[t+1] - q[t]| fps > vel_factor vmax`` (``vmax``: the
  G1's operating limits, :attr:`proact.robot.g1.G1Model.vel_limit`);
- acceleration: joint-frames with ``|q[t+1] - 2 q[t] + q[t-1]| fps^2 > acc_factor amax``;
- self-contact: frames whose smallest capsule-proxy distance is below ``contact_distance_m``
  (the distances measured by forward kinematics of the output, :func:`self_distances`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from proact._lazy import require
from proact.cli import load_defaults
from proact.errors import ConfigError


@dataclass(frozen=True)
class JointCheck:
    """The thresholds of :func:`count_joint_violations` (``configs/robot/joint_check.yaml``)."""

    range_tol_rad: float
    vel_factor: float
    acc_limit_rad_s2: float
    acc_factor: float
    contact_distance_m: float

    @classmethod
    def load(cls, **overrides: Any) -> JointCheck:
        """The YAML's thresholds, ``overrides`` (a key of the YAML each) over them."""
        values = load_defaults("robot/joint_check") | overrides
        unknown = set(values) - set(cls.__dataclass_fields__)
        if unknown:
            raise ConfigError(f"joint check: unknown threshold(s) {sorted(unknown)}")
        return cls(**{k: float(v) for k, v in values.items()})


VIOLATION_KEYS = ("range_violations", "velocity_violations", "acc_violations", "self_contact_frames")


def count_joint_violations(
    angles: np.ndarray, q_lower: np.ndarray, q_upper: np.ndarray, vel_limit: np.ndarray, fps: float,
    check: JointCheck, min_self_distance: np.ndarray | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Counts (see the module docstring) and extremes of one motion ``angles`` (T,J) against the
    joint box ``q_lower``/``q_upper``/``vel_limit`` (J,) at ``fps``; ``min_self_distance``
    (T,) per-frame closest proxy distance (m), None: self-contact not measured (None in the
    result). A clip of one frame has no velocity, of two no acceleration: those count 0 and
    their extremes are 0."""
    q = np.asarray(angles, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != len(q_lower):
        raise ConfigError(f"joint check: expected angles (T,{len(q_lower)}), got {q.shape}")
    if not np.isfinite(q).all():
        raise ConfigError("joint check: the angles contain NaN/Inf")
    tol = check.range_tol_rad
    out_of_range = (q < q_lower - tol) | (q > q_upper + tol)
    vel = np.abs(np.diff(q, axis=0)) * fps
    acc = np.abs(np.diff(q, 2, axis=0)) * fps**2
    ratio = vel / vel_limit
    out: dict[str, Any] = {
        "frames": len(q),
        "range_violations": int(out_of_range.sum()),
        "velocity_violations": int((ratio > check.vel_factor).sum()),
        "acc_violations": int((acc > check.acc_factor * check.acc_limit_rad_s2).sum()),
        "max_vel_ratio": float(ratio.max()) if len(ratio) else 0.0,
        "max_acc_rad_s2": float(acc.max()) if len(acc) else 0.0,
        "self_contact_frames": None,
        "min_self_distance_m": None,
    }
    if min_self_distance is not None:
        d = np.asarray(min_self_distance, dtype=np.float64)
        out["self_contact_frames"] = int((d < check.contact_distance_m).sum())
        out["min_self_distance_m"] = float(d.min()) if len(d) else None
    return out


def self_distances(g1: Any, data: Any, angles: np.ndarray, root_pos: np.ndarray | None = None) -> np.ndarray:
    """(T,) the smallest capsule-proxy distance (m) of each frame of ``angles`` (T,23), by
    MuJoCo forward kinematics of ``g1`` (a :class:`proact.robot.g1.G1Model` with proxies) in
    ``data``; ``root_pos`` (T,3) places a floating base (its orientation is left alone: only
    the relative limb poses collide)."""
    mujoco = require("mujoco", "the G1 self-distance check")
    m = g1.model
    qpos = data.qpos.copy()
    out = np.empty(len(angles))
    for t in range(len(angles)):
        qpos[g1.qadr] = angles[t]
        if g1.floating and root_pos is not None:
            qpos[0:3] = root_pos[t]
        data.qpos[:] = qpos
        mujoco.mj_kinematics(m, data)
        out[t] = g1.closest_pair(data)[0]
    return out


def violation_reasons(counts: dict[str, Any]) -> list[str]:
    """The verdict's reasons from :func:`count_joint_violations` counts: one line per count > 0
    (a self-contact count that was not measured is a reason too)."""
    labels = {"range_violations": "joint-range violations (joint-frames)",
              "velocity_violations": "velocity violations (joint-steps over the operating limit)",
              "acc_violations": "acceleration violations (joint-frames)",
              "self_contact_frames": "self-contact frames"}  # fmt: skip
    why = []
    for key, label in labels.items():
        n = counts.get(key)
        if n is None:
            why.append(f"{label}: not measured")
        elif n:
            why.append(f"{n} {label}")
    return why
