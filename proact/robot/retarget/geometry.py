"""Small rotation and filtering helpers of the retargeter (robot axes: x forward, y left, z up)."""

from __future__ import annotations

from typing import Any

import numpy as np

from proact._lazy import require
from proact.core.constants import FPS


def lowpass(x: np.ndarray, cutoff: float, fps: float = FPS) -> np.ndarray:
    signal = require("scipy.signal", "temporal filtering")
    if len(x) < 16:
        return x
    b, a = signal.butter(2, min(cutoff / (fps / 2), 0.99))
    return signal.filtfilt(b, a, x, axis=0)


def rot_z(yaw: Any) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros((*np.shape(yaw), 3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 2, 2] = c, -s, s, c, 1.0
    return R


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3,3) the smallest rotation taking direction ``a`` (3,) onto ``b`` (3,) (I if either is 0)."""
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-9 or nb < 1e-9:
        return np.eye(3)
    a, b = a / na, b / nb
    v, c = np.cross(a, b), float(a @ b)
    if c < -1 + 1e-9:  # opposite: any perpendicular axis, half a turn
        axis = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)
