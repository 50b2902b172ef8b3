"""The per-frame motion vector of the paper and the statistics that normalise it.

:class:`MotionFormat` lays out one frame of a human skeleton as ``J*3 + 6`` numbers (exp-maps,
root position, root velocity) and converts to and from joint rotations and positions, NumPy
or torch alike (the conversions are :mod:`proact.motion.rotations`'). :class:`NormStats` is
the per-dimension mean/std used to normalise motion (or audio) vectors.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from proact.core.constants import FPS
from proact.errors import DataError, MotionError
from proact.motion.rotations import as_float_array, expmap_to_rotmat, is_torch, xp_of
from proact.motion.skeleton import Skeleton


# --------------------------------------------------------------------------------------
# the J*3+6 motion vector
# --------------------------------------------------------------------------------------
class MotionFormat:
    """Per-frame motion vector of the paper for a human skeleton: ``D = J*3 + 6``.

    Layout of the last axis (J joints, root first, in skeleton order)::

        [0:3]          root exp-map (global orientation)
        [3:3J]         exp-maps of joints 1..J-1 (local, relative to the parent)
        [3J:3J+3]      root position (metres, Y-up)
        [3J+3:3J+6]    root velocity = per-frame root displacement * FPS (m/s);
                       frame 0 copies frame 1 so the sequence has no artificial spike

    Position and velocity are redundant on purpose (the paper's choice): the velocity makes
    translation easy to learn, the position anchors drift. ``decode`` reads the position by
    default; ``integrate_velocity=True`` rebuilds it from frame 0 and the velocities.
    """

    kind = "human_expmap"

    def __init__(self, skeleton: Any, name: str = "motion", fps: int = FPS) -> None:
        self.skeleton = skeleton
        self.name = name
        self.fps = int(fps)

    # ---- layout ------------------------------------------------------------------
    @property
    def num_joints(self) -> int:
        return int(self.skeleton.num_joints)

    @property
    def dim(self) -> int:
        return self.num_joints * 3 + 6

    @property
    def rot_slice(self) -> slice:
        return slice(0, self.num_joints * 3)

    @property
    def root_rot_slice(self) -> slice:
        return slice(0, 3)

    @property
    def root_pos_slice(self) -> slice:
        return slice(self.num_joints * 3, self.num_joints * 3 + 3)

    @property
    def root_vel_slice(self) -> slice:
        return slice(self.num_joints * 3 + 3, self.num_joints * 3 + 6)

    def channel_names(self) -> list[str]:
        """One name per dimension, e.g. ``'LeftElbow.ry'``, ``'root.vx'``."""
        names = [f"{j}.r{a}" for j in self.skeleton.names for a in "xyz"]
        return names + [f"root.p{a}" for a in "xyz"] + [f"root.v{a}" for a in "xyz"]

    # ---- encode / decode ------------------------------------------------------------
    def encode(self, expmap: Any, root_pos: Any) -> Any:
        """``expmap (..., T, J, 3)``, ``root_pos (..., T, 3)`` -> ``(..., T, D)``."""
        expmap, root_pos = as_float_array(expmap), as_float_array(root_pos)
        xp = xp_of(expmap)
        j = self.num_joints
        if tuple(expmap.shape[-2:]) != (j, 3):
            raise MotionError(
                None, f"{self.name}: exp-maps must be (..., T, {j}, 3), got {tuple(expmap.shape)}"
            )
        if tuple(root_pos.shape) != tuple(expmap.shape[:-2]) + (3,):
            raise MotionError(
                None,
                f"{self.name}: root_pos must be {tuple(expmap.shape[:-2]) + (3,)}, got {tuple(root_pos.shape)}",
            )
        t = expmap.shape[-3]
        if t >= 2:
            vel = (root_pos[..., 1:, :] - root_pos[..., :-1, :]) * float(self.fps)
            vel = xp.concatenate([vel[..., :1, :], vel], -2)
        else:
            vel = root_pos * 0.0
        flat = expmap.reshape(*expmap.shape[:-2], j * 3)
        parts = [flat, root_pos, vel]
        return xp.concatenate(parts, -1)

    def decode(self, x: Any, integrate_velocity: bool = False) -> tuple[Any, Any]:
        """``(..., T, D)`` -> ``(expmap (..., T, J, 3), root_pos (..., T, 3))``."""
        x = as_float_array(x)
        self.check_shape(x)
        j = self.num_joints
        expmap = x[..., : j * 3].reshape(*x.shape[:-1], j, 3)
        pos = x[..., self.root_pos_slice]
        if integrate_velocity:
            xp = xp_of(x)
            vel = x[..., self.root_vel_slice] / float(self.fps)
            # frame 0's velocity is a copy of frame 1's, so displacements start at frame 1
            steps = xp.cumsum(vel[..., 1:, :], -2)
            pos = pos[..., :1, :] + xp.concatenate([pos[..., :1, :] * 0.0, steps], -2)
        return expmap, pos

    def decode_rotmats(self, x: Any, integrate_velocity: bool = False) -> tuple[Any, Any]:
        """``(..., T, D)`` -> local rotation matrices ``(..., T, J, 3, 3)`` and root positions."""
        e, p = self.decode(x, integrate_velocity)
        return expmap_to_rotmat(e), p

    def positions(self, x: Any, integrate_velocity: bool = False) -> Any:
        """World joint positions ``(..., T, J, 3)`` of vectors ``(..., T, D)`` (FK, NumPy or torch).

        NumPy input with NaN/Inf raises :class:`MotionError` naming the frame and channel
        (joint); exp-maps always decode to rotations, so that is the only check. Tensors are
        not checked: a check would add a host sync to every training step.
        """
        if is_torch(x):
            r, p = self.decode_rotmats(x, integrate_velocity)
            return self.skeleton.fk_torch(r, p)
        r, p = self.decode_rotmats(self.validate(x), integrate_velocity)
        return self.skeleton.fk(r, p, check=False)

    # ---- validation -------------------------------------------------------------------
    def check_shape(self, x: Any, path: str | PathLike[str] | None = None) -> None:
        if x.ndim < 2 or x.shape[-1] != self.dim:
            raise MotionError(
                path,
                f"{self.name}: motion must be (..., T, {self.dim}) for {self.num_joints} joints, got {tuple(x.shape)}",
            )

    def validate(self, x: Any, path: str | PathLike[str] | None = None) -> Any:
        """Raise :class:`MotionError` (naming ``path``) on a wrong shape or NaN/Inf; return x."""
        x = as_float_array(x)
        self.check_shape(x, path)
        xp = xp_of(x)
        finite = xp.isfinite(x)
        if not bool(finite.all()):
            bad = (~finite).reshape(-1, x.shape[-1])
            n = int(bad.sum())
            frames = (bad.any(-1)).nonzero()
            first = int(frames[0][0]) if not is_torch(x) else int(frames[0])
            dim = int(bad[first].nonzero()[0][0]) if not is_torch(x) else int(bad[first].nonzero()[0])
            raise MotionError(
                path,
                f"{self.name}: {n} non-finite value(s) (NaN/Inf); first at flat frame {first}, "
                f"dim {dim} ({self.channel_names()[dim]})",
            )
        return x

    # ---- serialisation ---------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-safe description, stored in clip manifests and checkpoints."""
        sk = self.skeleton
        return {
            "kind": self.kind,
            "name": self.name,
            "fps": self.fps,
            "dim": self.dim,
            "joint_names": list(sk.names),
            "parents": [int(p) for p in sk.parents],
            "offsets": np.asarray(sk.offsets, dtype=np.float64).round(9).tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any], path: str | PathLike[str] | None = None) -> MotionFormat:
        try:
            if d.get("kind", cls.kind) != cls.kind:
                raise MotionError(path, f"motion format kind {d.get('kind')!r} is not {cls.kind!r}")
            sk = Skeleton(
                list(d["joint_names"]), [int(p) for p in d["parents"]], np.asarray(d["offsets"], float)
            )
            fmt = cls(sk, str(d.get("name", "motion")), int(d.get("fps", FPS)))
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, MotionError):
                raise
            raise MotionError(path, f"invalid motion format description: {exc!r}") from exc
        if "dim" in d and int(d["dim"]) != fmt.dim:
            raise MotionError(path, f"motion format says dim {d['dim']} but its skeleton gives {fmt.dim}")
        return fmt

    def __eq__(self, other: object) -> bool:
        return isinstance(other, MotionFormat) and self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash((self.kind, self.name, self.fps, tuple(self.skeleton.names)))

    def __repr__(self) -> str:
        return f"MotionFormat(name={self.name!r}, joints={self.num_joints}, dim={self.dim})"


# --------------------------------------------------------------------------------------
# normalisation statistics
# --------------------------------------------------------------------------------------
class NormStats:
    """Per-dimension mean/std used to normalise motion (or audio) vectors.

    ``std`` is floored (default 1e-3) so that constant dimensions (e.g. a joint that never
    moves in the training split) do not explode under normalisation.
    """

    def __init__(self, mean: Any, std: Any, std_floor: float = 1e-3) -> None:
        mean = np.asarray(mean.detach().cpu() if is_torch(mean) else mean, dtype=np.float64).reshape(-1)
        std = np.asarray(std.detach().cpu() if is_torch(std) else std, dtype=np.float64).reshape(-1)
        if mean.shape != std.shape:
            raise MotionError(None, f"mean {mean.shape} and std {std.shape} differ in shape")
        if not (np.isfinite(mean).all() and np.isfinite(std).all()):
            raise MotionError(None, "normalisation statistics contain NaN/Inf")
        self.std_floor = float(std_floor)
        self.mean = mean
        self.std = np.maximum(std, self.std_floor)

    @property
    def dim(self) -> int:
        return int(self.mean.shape[0])

    @classmethod
    def from_data(cls, x: Any, std_floor: float = 1e-3) -> NormStats:
        """Statistics over all leading dims of ``x (..., D)``."""
        a = np.asarray(x.detach().cpu() if is_torch(x) else x, dtype=np.float64)
        flat = a.reshape(-1, a.shape[-1])
        if not np.isfinite(flat).all():
            raise MotionError(None, "cannot compute statistics: data contains NaN/Inf")
        return cls(flat.mean(0), flat.std(0), std_floor)

    def _cast(self, x: Any) -> tuple[Any, Any]:
        if x.shape[-1] != self.dim:
            raise MotionError(None, f"data has last dim {x.shape[-1]}, statistics have {self.dim}")
        if is_torch(x):
            import torch

            return (
                torch.as_tensor(self.mean, dtype=x.dtype, device=x.device),
                torch.as_tensor(self.std, dtype=x.dtype, device=x.device),
            )
        dt = x.dtype if np.issubdtype(x.dtype, np.floating) else np.float64
        return self.mean.astype(dt), self.std.astype(dt)

    def normalize(self, x: Any) -> Any:
        x = as_float_array(x)
        m, s = self._cast(x)
        return (x - m) / s

    def denormalize(self, x: Any) -> Any:
        x = as_float_array(x)
        m, s = self._cast(x)
        return x * s + m

    def to_dict(self) -> dict[str, Any]:
        return {"mean": self.mean.tolist(), "std": self.std.tolist(), "std_floor": self.std_floor}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> NormStats:
        def arr(v: Any) -> np.ndarray:
            return np.asarray(v.detach().cpu() if is_torch(v) else v, dtype=np.float64)

        return cls(arr(d["mean"]), arr(d["std"]), float(d.get("std_floor", 1e-3)))

    def save(self, path: str | PathLike[str], prefix: str = "") -> None:
        """Write ``<prefix>mean``/``<prefix>std`` arrays to an ``.npz`` file."""
        np.savez(
            Path(path),
            **{
                f"{prefix}mean": self.mean,
                f"{prefix}std": self.std,
                f"{prefix}std_floor": np.float64(self.std_floor),
            },
        )

    @classmethod
    def load(cls, path: str | PathLike[str], prefix: str = "") -> NormStats:
        p = Path(path)
        if not p.is_file():
            raise DataError(p, "statistics file does not exist")
        try:
            with np.load(p) as z:
                mean, std = z[f"{prefix}mean"], z[f"{prefix}std"]
                floor = float(z[f"{prefix}std_floor"]) if f"{prefix}std_floor" in z.files else 1e-3
        except KeyError as exc:
            raise DataError(p, f"statistics file lacks array {exc}") from exc
        except (OSError, ValueError, EOFError) as exc:
            raise DataError(p, f"cannot read statistics: {exc}") from exc
        try:
            return cls(mean, std, floor)
        except MotionError as exc:
            raise DataError(p, exc.reason) from exc

    def __repr__(self) -> str:
        return f"NormStats(dim={self.dim})"


def format_to_json(fmt: MotionFormat) -> str:
    return json.dumps(fmt.to_dict())


__all__: Sequence[str] = [
    "MotionFormat",
    "NormStats",
]
