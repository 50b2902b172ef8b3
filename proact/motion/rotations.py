"""Rotation conversions, rotation checks and time continuity of rotation sequences.

Every conversion accepts a NumPy array *or* a torch tensor and returns the same kind
(batched over any leading dims, float32 or float64). The code is written once against the
small subset of the API that NumPy and torch share, so the two paths cannot drift apart;
torch is only imported when a tensor is passed in.

Conventions
-----------
* Quaternions are ``(w, x, y, z)``, unit norm, Hamilton product.
* Exp-maps (axis * angle, radians) are ``(..., 3)``; rotation matrices ``(..., 3, 3)`` act
  on column vectors (``v_world = R @ v_local``).
* Euler angles follow BVH: the order string lists the axes in channel order and the
  rotation is the *intrinsic* product, e.g. ``order="ZXY"`` means ``R = Rz(a0) @ Rx(a1) @ Ry(a2)``
  (case-insensitive; unlike scipy, lower case does not mean extrinsic).

Numerical care
--------------
* Near angle 0 the Rodrigues coefficients sin(t)/t, (1-cos t)/t^2 and the quaternion
  coefficients are replaced by Taylor series, so values *and torch gradients* stay exact
  (``torch.autograd.gradcheck`` passes at 1e-9 rad).
* rotmat -> exp-map goes through a quaternion built with Shepperd's method (largest
  diagonal pivot). Near pi the axis comes from the symmetric part of R, which stays
  well-conditioned where the antisymmetric part (sin t) vanishes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from proact.errors import MotionError

# below this angle (radians) Taylor series replace the closed forms: the closed forms lose
# about half the digits at 1e-4 and their gradients become 0/0 at exactly 0
_SMALL = 1e-4
_AXES = {"X": 0, "Y": 1, "Z": 2}
EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


# --------------------------------------------------------------------------------------
# backend helpers: the few places where NumPy and torch spell things differently
# --------------------------------------------------------------------------------------
def is_torch(x: Any) -> bool:
    return type(x).__module__.startswith("torch")


def xp_of(x: Any) -> Any:
    if is_torch(x):
        import torch

        return torch
    return np


def as_float_array(x: Any) -> Any:
    """Keep tensors as they are; turn anything else into a float NumPy array."""
    if is_torch(x):
        return x if x.is_floating_point() else x.double()
    a = np.asarray(x)
    return a if np.issubdtype(a.dtype, np.floating) else a.astype(np.float64)


def _eye_like(x: Any, shape: tuple[int, ...]) -> Any:
    if is_torch(x):
        import torch

        return torch.eye(3, dtype=x.dtype, device=x.device).expand(*shape, 3, 3)
    return np.broadcast_to(np.eye(3, dtype=x.dtype), (*shape, 3, 3))


def _take(x: Any, idx: Any, axis: int) -> Any:
    if is_torch(x):
        import torch

        return torch.take_along_dim(x, idx, dim=axis)
    return np.take_along_axis(x, idx, axis=axis)


def _check_last(x: Any, dims: tuple[int, ...], what: str) -> None:
    if tuple(x.shape[len(x.shape) - len(dims) :]) != dims:
        raise MotionError(None, f"{what} must have trailing shape {dims}, got {tuple(x.shape)}")


# --------------------------------------------------------------------------------------
# exp-map <-> rotation matrix
# --------------------------------------------------------------------------------------
def skew(v: Any) -> Any:
    """Cross-product matrix ``(..., 3) -> (..., 3, 3)``: ``skew(a) @ b == cross(a, b)``."""
    xp = xp_of(v)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = xp.zeros_like(x)
    return xp.stack([xp.stack([o, -z, y], -1), xp.stack([z, o, -x], -1), xp.stack([-y, x, o], -1)], -2)


def _sinc_terms(theta2: Any) -> tuple[Any, Any]:
    """``(sin t / t, (1 - cos t) / t^2)`` from ``t^2``, exact and differentiable at 0."""
    xp = xp_of(theta2)
    small = theta2 < _SMALL**2
    safe2 = xp.where(small, xp.ones_like(theta2), theta2)
    t = xp.sqrt(safe2)
    a_big = xp.sin(t) / t
    b_big = (1.0 - xp.cos(t)) / safe2
    a_small = 1.0 - theta2 / 6.0 + theta2 * theta2 / 120.0
    b_small = 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0
    return xp.where(small, a_small, a_big), xp.where(small, b_small, b_big)


def expmap_to_rotmat(v: Any) -> Any:
    """Exp-map (axis * angle) ``(..., 3)`` -> rotation matrix ``(..., 3, 3)`` (Rodrigues)."""
    v = as_float_array(v)
    _check_last(v, (3,), "exp-map")
    theta2 = (v * v).sum(-1)
    a, b = _sinc_terms(theta2)
    k = skew(v)
    eye = _eye_like(v, tuple(v.shape[:-1]))
    return eye + a[..., None, None] * k + b[..., None, None] * (k @ k)


def rotmat_to_expmap(r: Any) -> Any:
    """Rotation matrix ``(..., 3, 3)`` -> exp-map ``(..., 3)`` with angle in [0, pi]."""
    return quat_to_expmap(rotmat_to_quat(r))


# --------------------------------------------------------------------------------------
# quaternions (w, x, y, z)
# --------------------------------------------------------------------------------------
def quat_normalize(q: Any) -> Any:
    """Scale ``(..., 4)`` quaternions to unit norm."""
    xp = xp_of(q)
    n = xp.sqrt((q * q).sum(-1, keepdims=True))
    return q / xp.where(n > 0, n, xp.ones_like(n))


def quat_conj(q: Any) -> Any:
    """Conjugate (the inverse of a unit quaternion)."""
    q = as_float_array(q)
    xp = xp_of(q)
    return xp.stack([q[..., 0], -q[..., 1], -q[..., 2], -q[..., 3]], -1)


quat_inv = quat_conj


def quat_mul(p: Any, q: Any) -> Any:
    """Hamilton product ``p * q`` (apply q first, then p), broadcast over leading dims."""
    p, q = as_float_array(p), as_float_array(q)
    xp = xp_of(p)
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return xp.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        -1,
    )


def quat_rotate(q: Any, v: Any) -> Any:
    """Rotate vectors ``(..., 3)`` by unit quaternions ``(..., 4)``."""
    q, v = as_float_array(q), as_float_array(v)
    xp = xp_of(q)
    u = q[..., 1:]
    w = q[..., :1]
    cross = (lambda a, b: xp.linalg.cross(a, b, dim=-1)) if is_torch(q) else (lambda a, b: np.cross(a, b))
    u, v = u + v * 0.0, v + u * 0.0  # broadcast both to one shape
    t = 2.0 * cross(u, v)
    c = cross(u, t)
    return v + w * t + c


def quat_to_rotmat(q: Any) -> Any:
    """Unit quaternion ``(..., 4)`` -> rotation matrix ``(..., 3, 3)`` (normalises first)."""
    q = quat_normalize(as_float_array(q))
    _check_last(q, (4,), "quaternion")
    xp = xp_of(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return xp.stack(
        [
            xp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            xp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            xp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def rotmat_to_quat(r: Any) -> Any:
    """Rotation matrix ``(..., 3, 3)`` -> unit quaternion ``(..., 4)`` with ``w >= 0``.

    Shepperd's method: of the four algebraically equal formulas, use the one whose pivot
    (4w^2, 4x^2, 4y^2 or 4z^2) is largest, so no division by a small number happens. Near
    pi this takes the axis from the diagonal/symmetric part of R.
    """
    r = as_float_array(r)
    _check_last(r, (3, 3), "rotation matrix")
    xp = xp_of(r)
    m00, m01, m02 = r[..., 0, 0], r[..., 0, 1], r[..., 0, 2]
    m10, m11, m12 = r[..., 1, 0], r[..., 1, 1], r[..., 1, 2]
    m20, m21, m22 = r[..., 2, 0], r[..., 2, 1], r[..., 2, 2]
    piv = xp.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    # clamp keeps every branch finite (and its gradient), even the ones not selected
    s = 2.0 * xp.sqrt(xp.clip(piv, 1e-12, None))  # s = 4 * |component|
    s0, s1, s2, s3 = s[..., 0], s[..., 1], s[..., 2], s[..., 3]
    cands = xp.stack(
        [
            xp.stack([s0 / 4, (m21 - m12) / s0, (m02 - m20) / s0, (m10 - m01) / s0], -1),
            xp.stack([(m21 - m12) / s1, s1 / 4, (m01 + m10) / s1, (m02 + m20) / s1], -1),
            xp.stack([(m02 - m20) / s2, (m01 + m10) / s2, s2 / 4, (m12 + m21) / s2], -1),
            xp.stack([(m10 - m01) / s3, (m02 + m20) / s3, (m12 + m21) / s3, s3 / 4], -1),
        ],
        -2,
    )  # (..., 4 candidates, 4)
    best = xp.argmax(piv, -1)[..., None, None]
    idx = best.expand(*best.shape[:-1], 4) if is_torch(r) else np.broadcast_to(best, (*best.shape[:-1], 4))
    q = _take(cands, idx, -2)[..., 0, :]
    q = xp.where(q[..., :1] < 0, -q, q)
    return quat_normalize(q)


def expmap_to_quat(v: Any) -> Any:
    """Exp-map ``(..., 3)`` -> unit quaternion ``(..., 4)``."""
    v = as_float_array(v)
    _check_last(v, (3,), "exp-map")
    xp = xp_of(v)
    theta2 = (v * v).sum(-1)
    small = theta2 < _SMALL**2
    safe2 = xp.where(small, xp.ones_like(theta2), theta2)
    t = xp.sqrt(safe2)
    k_big = xp.sin(t / 2) / t
    k_small = 0.5 - theta2 / 48.0 + theta2 * theta2 / 3840.0
    k = xp.where(small, k_small, k_big)
    w = xp.where(small, 1.0 - theta2 / 8.0 + theta2 * theta2 / 384.0, xp.cos(t / 2))
    return xp.concatenate([w[..., None], v * k[..., None]], -1)


def quat_to_expmap(q: Any) -> Any:
    """Unit quaternion ``(..., 4)`` -> exp-map ``(..., 3)`` with angle in [0, pi].

    angle = 2 atan2(|xyz|, w) is well-conditioned everywhere (unlike acos(w) near 0 or
    asin(|xyz|) near pi); the sign flip to ``w >= 0`` picks the short way round.
    """
    q = quat_normalize(as_float_array(q))
    _check_last(q, (4,), "quaternion")
    xp = xp_of(q)
    q = xp.where(q[..., :1] < 0, -q, q)
    w = q[..., 0]
    u = q[..., 1:]
    n2 = (u * u).sum(-1)
    small = n2 < _SMALL**2
    safe_n = xp.sqrt(xp.where(small, xp.ones_like(n2), n2))
    f_big = 2.0 * xp.arctan2(safe_n, w) / safe_n
    # w ~ 1 here, so atan(n/w)/n = (1/w)(1 - n^2/(3w^2) + n^4/(5w^4))
    safe_w = xp.where(small, w, xp.ones_like(w))
    r2 = n2 / (safe_w * safe_w)
    f_small = 2.0 / safe_w * (1.0 - r2 / 3.0 + r2 * r2 / 5.0)
    return u * xp.where(small, f_small, f_big)[..., None]


def quat_slerp(q0: Any, q1: Any, t: Any) -> Any:
    """Spherical interpolation ``(..., 4), (..., 4), t (...) or float -> (..., 4)``.

    Takes the short arc (flips q1 when the dot product is negative) and falls back to a
    normalised lerp when the two are nearly equal, where slerp's 1/sin(omega) blows up.
    """
    q0, q1 = quat_normalize(as_float_array(q0)), quat_normalize(as_float_array(q1))
    xp = xp_of(q0)
    t = (
        xp.asarray(t, dtype=q0.dtype)
        if not is_torch(q0)
        else xp.as_tensor(t, dtype=q0.dtype, device=q0.device)
    )
    t = t[..., None] if t.ndim > 0 else t
    dot = (q0 * q1).sum(-1, keepdims=True)
    q1 = xp.where(dot < 0, -q1, q1)
    dot = xp.abs(dot)
    near = dot > 1.0 - 1e-7
    omega = xp.arccos(xp.clip(dot, -1.0, 1.0 - 1e-7))
    so = xp.sin(omega)
    a = xp.where(near, 1.0 - t, xp.sin((1.0 - t) * omega) / so)
    b = xp.where(near, t, xp.sin(t * omega) / so)
    return quat_normalize(a * q0 + b * q1)


# --------------------------------------------------------------------------------------
# Euler angles (intrinsic, BVH channel order)
# --------------------------------------------------------------------------------------
def _check_order(order: str) -> str:
    o = order.upper()
    if o not in EULER_ORDERS:
        raise ValueError(f"Euler order must be one of {EULER_ORDERS}, got {order!r}")
    return o


def axis_rotmat(axis: str, angle: Any) -> Any:
    """Rotation about one coordinate axis ``'X'|'Y'|'Z'``: angle ``(...)`` radians -> ``(..., 3, 3)``."""
    angle = as_float_array(angle)
    xp = xp_of(angle)
    c, s = xp.cos(angle), xp.sin(angle)
    o, i = xp.zeros_like(angle), xp.ones_like(angle)
    rows = {
        "X": [[i, o, o], [o, c, -s], [o, s, c]],
        "Y": [[c, o, s], [o, i, o], [-s, o, c]],
        "Z": [[c, -s, o], [s, c, o], [o, o, i]],
    }[axis.upper()]
    return xp.stack([xp.stack(r, -1) for r in rows], -2)


def euler_to_rotmat(angles: Any, order: str = "ZXY", degrees: bool = False) -> Any:
    """Euler angles ``(..., 3)`` in channel order -> ``(..., 3, 3)``; ``R = R_o0 @ R_o1 @ R_o2``."""
    o = _check_order(order)
    angles = as_float_array(angles)
    _check_last(angles, (3,), "Euler angles")
    if degrees:
        angles = angles * (np.pi / 180.0)
    r = axis_rotmat(o[0], angles[..., 0])
    r = r @ axis_rotmat(o[1], angles[..., 1])
    return r @ axis_rotmat(o[2], angles[..., 2])


def rotmat_to_euler(r: Any, order: str = "ZXY", degrees: bool = False) -> Any:
    """Rotation matrix ``(..., 3, 3)`` -> Euler angles ``(..., 3)`` in channel order.

    The middle angle lies in [-pi/2, pi/2], the others in (-pi, pi]. At gimbal lock
    (middle angle = +-pi/2) the third angle is set to 0 and the first absorbs the rotation.
    """
    o = _check_order(order)
    r = as_float_array(r)
    _check_last(r, (3, 3), "rotation matrix")
    xp = xp_of(r)
    i, j, k = (_AXES[c] for c in o)
    # +1 for cyclic orders (XYZ, YZX, ZXY), -1 for the others
    s = 1.0 if (j - i) % 3 == 1 else -1.0
    rik = r[..., i, k]
    cb = xp.sqrt(r[..., i, i] ** 2 + r[..., i, j] ** 2)
    b = xp.arctan2(s * rik, cb)
    locked = cb < 1e-7
    a_free = xp.arctan2(-s * r[..., j, k], r[..., k, k])
    c_free = xp.arctan2(-s * r[..., i, j], r[..., i, i])
    a_lock = xp.arctan2(s * r[..., k, j], r[..., j, j])
    a = xp.where(locked, a_lock, a_free)
    c = xp.where(locked, xp.zeros_like(c_free), c_free)
    out = xp.stack([a, b, c], -1)
    return out * (180.0 / np.pi) if degrees else out


# --------------------------------------------------------------------------------------
# derived helpers
# --------------------------------------------------------------------------------------
def quat_to_euler(q: Any, order: str = "ZXY", degrees: bool = False) -> Any:
    return rotmat_to_euler(quat_to_rotmat(q), order, degrees)


def euler_to_quat(angles: Any, order: str = "ZXY", degrees: bool = False) -> Any:
    return rotmat_to_quat(euler_to_rotmat(angles, order, degrees))


def expmap_to_euler(v: Any, order: str = "ZXY", degrees: bool = False) -> Any:
    return rotmat_to_euler(expmap_to_rotmat(v), order, degrees)


def euler_to_expmap(angles: Any, order: str = "ZXY", degrees: bool = False) -> Any:
    return rotmat_to_expmap(euler_to_rotmat(angles, order, degrees))


def rotation_angle(r: Any) -> Any:
    """Geodesic angle (radians, [0, pi]) of rotation matrices ``(..., 3, 3)``."""
    xp = xp_of(r)
    v = rotmat_to_expmap(r)
    return xp.sqrt((v * v).sum(-1))


#: largest accepted entry of ``|R^T R - I|``: float32 round trips stay near 1e-6, while a
#: scaled, sheared or transposed-by-mistake matrix is off by far more than 1e-2
ROTATION_ATOL = 1e-3


def _where(index: tuple[int, ...], names: Sequence[str] | None) -> str:
    """``(frame..., joint)`` index -> ``'frame 12, joint LeftElbow'``."""
    *lead, j = index
    joint = f"joint {names[j]!r}" if names is not None and j < len(names) else f"joint {j}"
    if not lead:
        return joint
    frame = lead[0] if len(lead) == 1 else tuple(lead)
    return f"frame {frame}, {joint}"


def check_finite_array(x: Any, what: str, names: Sequence[str] | None = None) -> None:
    """Raise :class:`MotionError` if NumPy ``x (..., J, 3)`` (or ``(..., 3)`` with ``names``
    None) has NaN/Inf, naming the first bad frame (and joint). One vectorised test."""
    x = np.asarray(x)
    finite = np.isfinite(x)
    if finite.all():
        return
    bad = ~finite.all(-1)
    idx = tuple(int(i) for i in np.argwhere(bad)[0])
    where = _where(idx, names) if names is not None else f"frame {idx[0] if len(idx) == 1 else idx}"
    raise MotionError(None, f"{what}: {where} is not finite (NaN/Inf; {int(bad.sum())} bad vector(s) in all)")


def _rotation_error(r: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` -> ``(...)`` how far each matrix is from a proper rotation (NaN if non-finite).

    With columns ``a, b, c``: the largest of ``| |a|^2 - 1 |``, ``| |b|^2 - 1 |``, ``|a.b|`` and
    ``|a x b - c|``. It is 0 exactly for rotations: ``a, b`` orthonormal and ``c = a x b``
    make ``R`` orthonormal with det +1, and a reflection (``c = -a x b``) scores 2. Written
    out per component because NumPy's batched 3x3 matmul is slower than the FK it guards.
    """
    a0, a1, a2 = r[..., 0, 0], r[..., 1, 0], r[..., 2, 0]
    b0, b1, b2 = r[..., 0, 1], r[..., 1, 1], r[..., 2, 1]
    err = np.abs(a0 * a0 + a1 * a1 + a2 * a2 - 1.0)
    for term in (
        b0 * b0 + b1 * b1 + b2 * b2 - 1.0,
        a0 * b0 + a1 * b1 + a2 * b2,
        a1 * b2 - a2 * b1 - r[..., 0, 2],
        a2 * b0 - a0 * b2 - r[..., 1, 2],
        a0 * b1 - a1 * b0 - r[..., 2, 2],
    ):
        err = np.maximum(err, np.abs(term))  # NaN propagates, so non-finite matrices fail too
    return err


def check_rotmats(
    r: Any, names: Sequence[str] | None = None, what: str = "rotations", atol: float = ROTATION_ATOL
) -> None:
    """Raise :class:`MotionError` unless NumPy ``r (..., J, 3, 3)`` are all rotations.

    A matrix fails when it has NaN/Inf, is not orthonormal or is a reflection (det -1),
    measured by :func:`_rotation_error` against ``atol``. The message names the first bad
    frame and joint (``names`` gives joint names) and what is wrong. Cost: a few
    element-wise passes, about a quarter of a NumPy FK on the same array.
    """
    r = np.asarray(r)
    if r.shape[-2:] != (3, 3) or r.ndim < 3:
        raise MotionError(None, f"{what}: rotations must be (..., J, 3, 3), got {r.shape}")
    err = _rotation_error(r)
    bad = ~(err <= atol)  # written so NaN counts as bad
    if not bad.any():
        return
    idx = tuple(int(i) for i in np.argwhere(bad)[0])
    m = r[idx]
    if not np.isfinite(m).all():
        why = "has NaN/Inf"
    else:
        det = float(np.linalg.det(m))
        why = (
            f"is a reflection (det {det:.3g})"
            if det < 0
            else f"is not a rotation (off by {float(err[idx]):.3g} > {atol:g}, det {det:.3g})"
        )
    raise MotionError(
        None, f"{what}: {_where(idx, names)}: matrix {why} ({int(bad.sum())} bad matrices in all)"
    )


def unwrap_expmap(v: np.ndarray, axis: int = 0) -> np.ndarray:
    """Make an exp-map sequence continuous in time (NumPy).

    ``axis * angle`` and ``axis * (angle - 2 pi k)`` are the same rotation; converters
    return angles in [0, pi], so a joint turning through pi jumps from ~pi*a to ~-pi*a.
    For each frame, choose the equivalent exp-map closest to the previous frame's, which
    gives the generator a smooth target. Rotations are unchanged.

    Args:
        v: ``(..., T, ..., 3)`` exp-maps with time along ``axis``.
    """
    v = np.moveaxis(np.asarray(v, dtype=np.float64), axis, 0).copy()
    two_pi = 2.0 * np.pi
    for t in range(1, v.shape[0]):
        cur, prev = v[t], v[t - 1]
        theta = np.linalg.norm(cur, axis=-1, keepdims=True)
        ok = theta > 1e-6
        a = np.where(ok, cur / np.where(ok, theta, 1.0), 0.0)
        proj = (a * prev).sum(-1, keepdims=True)
        k = np.round((proj - theta) / two_pi)
        out = a * (theta + two_pi * k)
        # near the identity the axis is undefined: borrow the previous frame's axis, so a
        # joint passing through 2 pi keeps counting (costs at most 1e-6 rad of rotation)
        pn = np.linalg.norm(prev, axis=-1, keepdims=True)
        pa = prev / np.where(pn > 0, pn, 1.0)
        along = (cur * pa).sum(-1, keepdims=True)
        kk = np.round((pn - along) / two_pi)
        near = pa * (along + two_pi * kk)
        v[t] = np.where(ok, out, np.where(pn > np.pi, near, cur))
    return np.moveaxis(v, 0, axis)


def quat_continuity(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip quaternion signs along time so consecutive frames have positive dot products.

    ``q`` and ``-q`` are the same rotation; converters return ``w >= 0``, which makes a
    sequence jump sign whenever a rotation passes pi. Rotations are unchanged.
    """
    q = np.moveaxis(np.asarray(q, dtype=np.float64), axis, 0).copy()
    if q.shape[0] > 1:
        dots = (q[1:] * q[:-1]).sum(-1, keepdims=True)
        # flip parity accumulates: frame t flips if an odd number of earlier sign changes
        flips = np.cumsum(dots < 0, axis=0) % 2
        q[1:] = np.where(flips == 1, -q[1:], q[1:])
    return np.moveaxis(q, 0, axis)


__all__: Sequence[str] = [
    "EULER_ORDERS",
    "ROTATION_ATOL",
    "axis_rotmat",
    "check_finite_array",
    "check_rotmats",
    "euler_to_expmap",
    "euler_to_quat",
    "euler_to_rotmat",
    "expmap_to_euler",
    "expmap_to_quat",
    "expmap_to_rotmat",
    "quat_conj",
    "quat_continuity",
    "quat_inv",
    "quat_mul",
    "quat_normalize",
    "quat_rotate",
    "quat_slerp",
    "quat_to_euler",
    "quat_to_expmap",
    "quat_to_rotmat",
    "rotation_angle",
    "rotmat_to_euler",
    "rotmat_to_expmap",
    "rotmat_to_quat",
    "skew",
    "unwrap_expmap",
]
