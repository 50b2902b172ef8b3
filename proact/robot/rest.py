"""Source axes and rest pose, read from the skeleton's OFFSETs.

- :func:`axis_change`: the (3,3) rotation from source axes to robot axes (x forward,
  y left, z up); it applies to the whole rest frame, i.e. to every FK position and
  rotation, not only to the root.
- :func:`detect_axes`: up from the root -> head chain of the rest pose, forward from the
  feet (toe ahead of ankle), else from the hips' (or shoulders') left-right axis crossed
  with up. Each snapped to the nearest signed axis; the result says how it was found.
- :func:`side_problems`: every joint mapped to a left robot frame must lie on the
  source's left in the rest pose (catches swapped maps and flipped forward axes).
- :func:`axes_problems`: after the axis change the rest skeleton must stand (root ->
  head within 30 degrees of up) and its feet point forward (catches a forced wrong up
  or forward axis).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from proact.errors import ConfigError, RetargetError

_AXES = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}


def _axis_vec(a: str) -> np.ndarray:
    a = a.strip().lower()
    sign = -1.0 if a.startswith("-") else 1.0
    if a.lstrip("+-") not in _AXES:
        raise ConfigError(f"axis must be x/y/z with optional sign, got {a!r}")
    return sign * np.array(_AXES[a.lstrip("+-")], float)


def axis_change(up: str = "y", forward: str = "z") -> np.ndarray:
    """(3,3) C with robot = C @ source, for a source whose ``up``/``forward`` axes are
    given as 'x', '-y', ... (robot: x forward, y left, z up)."""
    u, f = _axis_vec(up), _axis_vec(forward)
    if abs(u @ f) > 1e-9:
        raise ConfigError(f"up {up!r} and forward {forward!r} must be orthogonal")
    left = np.cross(u, f)
    return np.stack([f, left, u])


def _snap(v: np.ndarray) -> tuple[str, float]:
    """Nearest signed axis name of ``v`` (3,) and the angle to it (degrees)."""
    n = v / max(float(np.linalg.norm(v)), 1e-12)
    i = int(np.argmax(np.abs(n)))
    name = ("-" if n[i] < 0 else "") + "xyz"[i]
    return name, float(np.degrees(np.arccos(min(1.0, abs(n[i])))))


@dataclass
class Axes:
    """Source axes: ``up``/``forward`` names, how each was found, the angle (degrees)
    between the rest skeleton's own direction and the snapped axis."""

    up: str
    forward: str
    up_how: str
    forward_how: str
    up_off_deg: float = 0.0
    forward_off_deg: float = 0.0

    def describe(self) -> str:
        return (f"up {self.up} ({self.up_how}, {self.up_off_deg:.0f} deg off the axis), "
                f"forward {self.forward} ({self.forward_how}, {self.forward_off_deg:.0f} deg off)")  # fmt: skip


def _head_joint(skeleton: object, joints: dict[str, str]) -> int:
    sk = skeleton
    if "head" in joints:
        return sk.index(joints["head"])  # type: ignore[attr-defined]
    named = [i for i, n in enumerate(sk.names) if "head" in n.lower()]  # type: ignore[attr-defined]
    if named:
        return named[0]
    raise RetargetError("cannot detect the up axis: no head joint mapped or named; pass source_up=")


def detect_axes(
    skeleton: object, joints: dict[str, str], hip_joints: tuple[str, str] | None = None,
    up: str | None = None, forward: str | None = None,
) -> Axes:  # fmt: skip
    """Detect the missing ones of ``up``/``forward`` from the rest pose (see module doc)."""
    sk = skeleton
    rest = sk.rest_positions()  # type: ignore[attr-defined]
    rest = rest - rest[0]
    if up is None:
        h = _head_joint(sk, joints)
        up, off = _snap(rest[h])
        up_how, up_off = f"root->{sk.names[h]} in the rest pose", off  # type: ignore[attr-defined]
    else:
        up_how, up_off = "given", 0.0
    u = _axis_vec(up)
    if forward is not None:
        axes = Axes(up, forward, up_how, "given", up_off, 0.0)
        axis_change(up, forward)  # orthogonality
        return axes
    fwd, how = None, ""
    feet = [joints[f] for f in ("left_ankle_roll_link", "right_ankle_roll_link") if f in joints]
    toes = []
    for a in feet:
        ai = sk.index(a)  # type: ignore[attr-defined]
        kids = sk.children[ai]  # type: ignore[attr-defined]
        if kids:
            toes.append(rest[kids[0]] - rest[ai])
        elif ai in sk.end_sites:  # type: ignore[attr-defined]
            toes.append(sk.end_sites[ai].copy())  # type: ignore[attr-defined]
    if toes:
        t = np.mean(toes, axis=0)
        t = t - (t @ u) * u
        if np.linalg.norm(t) > 1e-6 * max(1.0, float(np.abs(rest).max())):
            fwd, how = t, "ankle->toe in the rest pose"
    if fwd is None:
        pair = hip_joints
        if pair is None and "left_shoulder_roll_link" in joints and "right_shoulder_roll_link" in joints:
            pair = (joints["left_shoulder_roll_link"], joints["right_shoulder_roll_link"])
        if pair is None:
            raise RetargetError(
                "cannot detect the forward axis (no feet, hips or shoulders mapped); pass source_forward="
            )
        left = rest[sk.index(pair[0])] - rest[sk.index(pair[1])]  # type: ignore[attr-defined]
        fwd, how = np.cross(left, u), f"({pair[0]} - {pair[1]}) x up"
    forward, f_off = _snap(fwd)
    if forward.lstrip("-") == up.lstrip("-"):
        raise RetargetError(
            f"detected forward {forward} is the up axis {up}: pass source_up= and source_forward="
        )
    return Axes(up, forward, up_how, how, up_off, f_off)


def side_problems(
    skeleton: object, C: np.ndarray, joints: dict[str, str], hip_joints: tuple[str, str]
) -> list[str]:
    """Mapped left joints on the source's right (or right on the left) in the rest pose,
    in robot axes (y = left). Empty when the sides agree."""
    sk = skeleton
    rest = sk.rest_positions()  # type: ignore[attr-defined]
    y = (rest - rest[0]) @ C[1]
    scale = max(float(np.ptp(rest, axis=0).max()), 1e-9)
    items = [(f, j) for f, j in joints.items() if f.startswith(("left_", "right_"))]
    items += [("left hip_joint", hip_joints[0]), ("right hip_joint", hip_joints[1])]
    out = []
    for f, j in items:
        yj = float(y[sk.index(j)]) / scale  # type: ignore[attr-defined]
        if f.startswith("left") and yj < -0.01:
            out.append(f"{f} <- '{j}' lies on the source's right")
        elif f.startswith("right") and yj > 0.01:
            out.append(f"{f} <- '{j}' lies on the source's left")
    return out


def axes_problems(
    skeleton: object, C: np.ndarray, joints: dict[str, str], max_deg: float = 30.0
) -> list[str]:
    """Why the rest skeleton does not stand upright and face +x after ``C`` (empty: fine)."""
    sk = skeleton
    rest = sk.rest_positions() @ C.T  # type: ignore[attr-defined]
    rest = rest - rest[0]
    out: list[str] = []
    try:
        h = _head_joint(sk, joints)
    except RetargetError:
        return out
    v = rest[h] / max(float(np.linalg.norm(rest[h])), 1e-12)
    tilt = float(np.degrees(np.arccos(np.clip(v[2], -1, 1))))
    if tilt > max_deg:
        out.append(
            f"after the axis change the root->{sk.names[h]} chain is {tilt:.0f} deg from up: "  # type: ignore[attr-defined]
            "wrong source_up/source_forward?"
        )
    for f in ("left_ankle_roll_link", "right_ankle_roll_link"):
        if f not in joints:
            continue
        a = sk.index(joints[f])  # type: ignore[attr-defined]
        kids = sk.children[a]  # type: ignore[attr-defined]
        toe = rest[kids[0]] - rest[a] if kids else (C @ sk.end_sites[a] if a in sk.end_sites else None)  # type: ignore[attr-defined]
        if toe is None or np.linalg.norm(toe[:2]) < 1e-9:
            continue
        yaw = float(np.degrees(np.arctan2(toe[1], toe[0])))
        if abs(yaw) > 60.0:
            out.append(
                f"after the axis change the {f.split('_')[0]} foot points {yaw:.0f} deg away from forward"
            )
    return out
