"""Kinematic skeletons and batched forward kinematics (NumPy and torch).

A :class:`Skeleton` is joint names, parent indices (topologically ordered, root first with
parent -1) and rest offsets: the translation of each joint in its parent's frame. The root's
offset is its rest position only; FK places the root at the ``root_pos`` it is given.

World transforms follow BVH::

    W_0 = R_0,            p_0 = root_pos
    W_j = W_parent @ R_j, p_j = p_parent + W_parent @ offset_j

Presets are in metres with Y up, the character facing +Z (its left is +X), rest pose a
T-pose (arms horizontal along +-X).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from os import PathLike
from typing import Any

import numpy as np

from proact.errors import MotionError
from proact.motion.bvh_hierarchy import BVHHierarchy, scan_hierarchy
from proact.motion.rotations import check_finite_array, check_rotmats, expmap_to_rotmat, is_torch, xp_of


class Skeleton:
    """Joint hierarchy with rest offsets.

    Args:
        names: joint names, unique, in topological order.
        parents: parent index per joint; ``parents[0] == -1`` and ``parents[j] < j``.
        offsets: ``(J, 3)`` rest translation of each joint in its parent's frame.
        end_sites: optional ``{joint index: (3,) offset}`` of BVH End Sites (leaf tips);
            kept for writing BVH and for rendering, ignored by :meth:`fk`.
    """

    def __init__(
        self,
        names: Sequence[str],
        parents: Sequence[int],
        offsets: Any,
        end_sites: dict[int, Any] | None = None,
    ) -> None:
        names = [str(n) for n in names]
        parents = [int(p) for p in parents]
        offsets = np.asarray(offsets, dtype=np.float64)
        j = len(names)
        if j == 0:
            raise MotionError(None, "a skeleton needs at least one joint")
        if len(parents) != j or offsets.shape != (j, 3):
            raise MotionError(
                None,
                f"skeleton has {j} names, {len(parents)} parents and offsets {offsets.shape}; expected ({j}, 3)",
            )
        if len(set(names)) != j:
            dup = sorted({n for n in names if names.count(n) > 1})
            raise MotionError(None, f"duplicate joint names: {dup}")
        if parents[0] != -1:
            raise MotionError(None, f"joint 0 ({names[0]}) must be the root (parent -1), got {parents[0]}")
        for i in range(1, j):
            if not 0 <= parents[i] < i:
                raise MotionError(
                    None,
                    f"joint {i} ({names[i]}) has parent {parents[i]}; parents must precede their children",
                )
        if not np.isfinite(offsets).all():
            raise MotionError(None, "skeleton offsets contain NaN/Inf")
        self.names = names
        self.parents = parents
        self.offsets = offsets
        self.end_sites = {
            int(k): np.asarray(v, dtype=np.float64).reshape(3) for k, v in (end_sites or {}).items()
        }
        self._index = {n: i for i, n in enumerate(names)}

    # ---- structure ------------------------------------------------------------------
    @property
    def num_joints(self) -> int:
        return len(self.names)

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"no joint named {name!r}; joints are {self.names}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._index

    @property
    def children(self) -> list[list[int]]:
        out: list[list[int]] = [[] for _ in self.names]
        for i, p in enumerate(self.parents):
            if p >= 0:
                out[p].append(i)
        return out

    def descendants(self, joint: int | str) -> list[int]:
        """All joints below ``joint`` (excluding it), in skeleton order."""
        j = self.index(joint) if isinstance(joint, str) else int(joint)
        below = {j}
        for i in range(j + 1, self.num_joints):
            if self.parents[i] in below:
                below.add(i)
        below.discard(j)
        return sorted(below)

    def chain(self, joint: int | str) -> list[int]:
        """Indices from the root down to ``joint`` (inclusive)."""
        j = self.index(joint) if isinstance(joint, str) else int(joint)
        out = []
        while j >= 0:
            out.append(j)
            j = self.parents[j]
        return out[::-1]

    def bone_lengths(self) -> np.ndarray:
        """``(J,)`` length of each joint's offset (0 for the root)."""
        lengths = np.linalg.norm(self.offsets, axis=-1)
        lengths[0] = 0.0
        return lengths

    def subset(self, names: Iterable[str]) -> Skeleton:
        """Skeleton of the given joints (root included automatically).

        A kept joint whose parent is dropped hangs from its nearest kept ancestor with the
        summed rest offsets of the dropped chain, which is exact in the rest pose only.
        """
        keep = {self.index(n) for n in names} | {0}
        order = sorted(keep)
        new_index = {old: new for new, old in enumerate(order)}
        parents, offsets = [], []
        for old in order:
            off = self.offsets[old].copy()
            p = self.parents[old]
            while p >= 0 and p not in keep:
                off += self.offsets[p]
                p = self.parents[p]
            parents.append(new_index[p] if p >= 0 else -1)
            offsets.append(off)
        ends = {new_index[k]: v for k, v in self.end_sites.items() if k in keep}
        return Skeleton([self.names[i] for i in order], parents, np.stack(offsets), ends)

    def scaled(self, factor: float) -> Skeleton:
        """Copy with all offsets multiplied by ``factor`` (unit conversion)."""
        return Skeleton(
            self.names,
            self.parents,
            self.offsets * factor,
            {k: v * factor for k, v in self.end_sites.items()},
        )

    @classmethod
    def from_bvh_hierarchy(cls, hierarchy: BVHHierarchy) -> Skeleton:
        """The skeleton of a parsed BVH HIERARCHY (file units, End Sites kept)."""
        return cls(hierarchy.names, hierarchy.parents, hierarchy.offsets, hierarchy.end_sites)

    @classmethod
    def from_bvh_header(
        cls, text: str, path: str | PathLike[str] | None = None, scale: float = 1.0
    ) -> Skeleton:
        """Parse the HIERARCHY of a BVH text (the MOTION part may be absent).

        ``scale`` multiplies the offsets (0.01 turns centimetres into metres).
        """
        skel = cls.from_bvh_hierarchy(scan_hierarchy(text.splitlines(), None if path is None else str(path)))
        return skel.scaled(scale) if scale != 1.0 else skel

    # ---- forward kinematics ---------------------------------------------------------------
    def _check_fk(self, rotmats: Any, root_pos: Any) -> None:
        j = self.num_joints
        if tuple(rotmats.shape[-3:]) != (j, 3, 3):
            raise MotionError(None, f"FK needs local rotations (..., {j}, 3, 3), got {tuple(rotmats.shape)}")
        if tuple(root_pos.shape[-1:]) != (3,):
            raise MotionError(None, f"FK needs root positions (..., 3), got {tuple(root_pos.shape)}")

    def fk(
        self,
        rotmats: Any,
        root_pos: Any,
        offsets: Any | None = None,
        return_rotations: bool = False,
        check: bool = True,
    ) -> Any:
        """World joint positions with NumPy.

        Args:
            rotmats: ``(..., J, 3, 3)`` local rotations (root's is its global orientation).
            root_pos: ``(..., 3)`` root positions (broadcast against ``rotmats``' leading dims).
            offsets: optional ``(J, 3)`` or ``(..., J, 3)`` per-frame offsets replacing the
                rest offsets (BVH joints with translation channels).
            return_rotations: also return the ``(..., J, 3, 3)`` world rotations.
            check: refuse NaN/Inf and non-rotations (:class:`MotionError` naming frame and
                joint), since FK would turn them into plausible-looking but wrong positions.
                Callers whose rotations are rotations by construction (decoded exp-maps or
                Euler angles they checked for NaN) pass ``False`` to skip the second pass.

        Returns:
            ``(..., J, 3)`` positions (and rotations when asked).
        """
        rotmats = (
            np.asarray(rotmats, dtype=np.float64)
            if not np.issubdtype(np.asarray(rotmats).dtype, np.floating)
            else np.asarray(rotmats)
        )
        root_pos = np.asarray(root_pos, dtype=rotmats.dtype)
        self._check_fk(rotmats, root_pos)
        if check:
            check_rotmats(rotmats, self.names, what="FK")
            check_finite_array(root_pos, "FK root positions")
            if offsets is not None:
                check_finite_array(np.asarray(offsets), "FK offsets", self.names)
        off = (self.offsets if offsets is None else np.asarray(offsets)).astype(rotmats.dtype)
        lead = np.broadcast_shapes(rotmats.shape[:-3], root_pos.shape[:-1])
        rotmats = np.broadcast_to(rotmats, (*lead, *rotmats.shape[-3:]))
        return self._fk_chain(rotmats, np.broadcast_to(root_pos, (*lead, 3)), off, return_rotations)

    def fk_torch(
        self,
        rotmats: Any,
        root_pos: Any,
        offsets: Any | None = None,
        return_rotations: bool = False,
    ) -> Any:
        """Same as :meth:`fk` for torch tensors, differentiable (no in-place writes).

        Unchecked on purpose: a NaN/rotation test on a tensor is a host sync per call, and
        this runs inside training steps, which check their loss for NaN instead.
        """
        import torch

        self._check_fk(rotmats, root_pos)
        if offsets is None:
            off = torch.as_tensor(self.offsets, dtype=rotmats.dtype, device=rotmats.device)
        else:
            off = torch.as_tensor(offsets, dtype=rotmats.dtype, device=rotmats.device)
        lead = torch.broadcast_shapes(rotmats.shape[:-3], root_pos.shape[:-1])
        rotmats = rotmats.expand(*lead, *rotmats.shape[-3:])
        return self._fk_chain(rotmats, root_pos.to(rotmats.dtype).expand(*lead, 3), off, return_rotations)

    def _fk_chain(self, rotmats: Any, root_pos: Any, off: Any, return_rotations: bool) -> Any:
        """The FK recursion of :meth:`fk` and :meth:`fk_torch` on prepared inputs, NumPy or
        torch by type: local rotations ``(..., J, 3, 3)`` and root positions ``(..., 3)``
        broadcast to the same leading dims, offsets ``(J, 3)`` or ``(..., J, 3)``.

        Per-joint results are collected and stacked once (no in-place writes), so torch
        autograd runs through it. Returns ``(..., J, 3)`` positions (and ``(..., J, 3, 3)``
        world rotations)."""
        torch_in = is_torch(rotmats)
        world_r = [rotmats[..., 0, :, :]]
        pos = [root_pos]
        for j in range(1, self.num_joints):
            p = self.parents[j]
            wp = world_r[p]
            # each backend keeps the product it always used, so results stay the same digits
            if torch_in:
                step = (wp @ off[..., j, :, None])[..., 0]
            else:
                step = np.einsum("...ab,...b->...a", wp, off[..., j, :])
            pos.append(pos[p] + step)
            world_r.append(wp @ rotmats[..., j, :, :])
        xp = xp_of(rotmats)
        positions = xp.stack(pos, -2)
        return (positions, xp.stack(world_r, -3)) if return_rotations else positions

    def fk_expmap(self, expmap: Any, root_pos: Any) -> Any:
        """FK from exp-maps ``(..., J, 3)``; NumPy or torch by input type."""
        r = expmap_to_rotmat(expmap)
        return self.fk_torch(r, root_pos) if is_torch(r) else self.fk(r, root_pos)

    def rest_positions(self) -> np.ndarray:
        """``(J, 3)`` world positions of the rest pose with the root at its rest offset."""
        eye = np.broadcast_to(np.eye(3), (self.num_joints, 3, 3))
        return self.fk(eye, self.offsets[0])

    def end_site_positions(self, world_pos: Any, world_rot: Any) -> tuple[list[int], Any]:
        """Positions ``(..., E, 3)`` of the End Sites given FK's world positions/rotations."""
        joints = sorted(self.end_sites)
        if not joints:
            return [], world_pos[..., :0, :]
        if type(world_pos).__module__.startswith("torch"):
            import torch

            ends = [
                world_pos[..., j, :]
                + (
                    world_rot[..., j, :, :]
                    @ torch.as_tensor(self.end_sites[j], dtype=world_pos.dtype, device=world_pos.device)[
                        :, None
                    ]
                )[..., 0]
                for j in joints
            ]
            return joints, torch.stack(ends, -2)
        ends = [world_pos[..., j, :] + world_rot[..., j, :, :] @ self.end_sites[j] for j in joints]
        return joints, np.stack(ends, -2)

    # ---- misc -----------------------------------------------------------------------------
    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Skeleton)
            and self.names == other.names
            and self.parents == other.parents
            and np.allclose(self.offsets, other.offsets)
        )

    def __hash__(self) -> int:  # consistent with __eq__ (equal skeletons share names/parents)
        return hash((tuple(self.names), tuple(self.parents)))

    def __repr__(self) -> str:
        return f"Skeleton({self.num_joints} joints, root={self.names[0]!r})"


# --------------------------------------------------------------------------------------
# presets
# --------------------------------------------------------------------------------------
def _mirror(side_from: str, side_to: str, joints: list[tuple[str, str, tuple[float, float, float]]]):
    out = []
    for name, parent, (x, y, z) in joints:
        out.append((name.replace(side_from, side_to), parent.replace(side_from, side_to), (-x, y, z)))
    return out


def _build(
    joints: list[tuple[str, str | None, tuple[float, float, float]]], ends: dict[str, tuple]
) -> Skeleton:
    names = [n for n, _, _ in joints]
    idx = {n: i for i, n in enumerate(names)}
    parents = [-1 if p is None else idx[p] for _, p, _ in joints]
    offsets = np.array([o for _, _, o in joints], dtype=np.float64)
    return Skeleton(names, parents, offsets, {idx[k]: np.array(v, float) for k, v in ends.items()})


def synthetic_skeleton() -> Skeleton:
    """The synthdyad human: 24 joints, metres, Y up, facing +Z, rest pose a T-pose.

    Proportions of an adult of about 1.75 m (hips 0.95 m, shoulders 1.43 m, arm span
    ~1.74 m). End Sites: head top, finger tips, toe tips.
    """
    left_arm = [
        ("LeftCollar", "UpperChest", (0.04, 0.11, 0.0)),
        ("LeftShoulder", "LeftCollar", (0.15, 0.0, 0.0)),
        ("LeftElbow", "LeftShoulder", (0.28, 0.0, 0.0)),
        ("LeftWrist", "LeftElbow", (0.25, 0.0, 0.0)),
        ("LeftHand", "LeftWrist", (0.09, 0.0, 0.0)),
    ]
    left_leg = [
        ("LeftHip", "Hips", (0.09, -0.05, 0.0)),
        ("LeftKnee", "LeftHip", (0.0, -0.42, 0.0)),
        ("LeftAnkle", "LeftKnee", (0.0, -0.40, 0.0)),
        ("LeftToe", "LeftAnkle", (0.0, -0.06, 0.13)),
    ]
    joints: list[tuple[str, str | None, tuple[float, float, float]]] = [
        ("Hips", None, (0.0, 0.95, 0.0)),
        ("Spine", "Hips", (0.0, 0.10, 0.0)),
        ("Chest", "Spine", (0.0, 0.13, -0.01)),
        ("UpperChest", "Chest", (0.0, 0.14, 0.0)),
        ("Neck", "UpperChest", (0.0, 0.16, 0.01)),
        ("Head", "Neck", (0.0, 0.10, 0.02)),
    ]
    joints += left_arm + _mirror("Left", "Right", left_arm)  # type: ignore[arg-type]
    joints += left_leg + _mirror("Left", "Right", left_leg)  # type: ignore[arg-type]
    ends = {
        "Head": (0.0, 0.17, 0.0),
        "LeftHand": (0.09, 0.0, 0.0),
        "RightHand": (-0.09, 0.0, 0.0),
        "LeftToe": (0.0, 0.0, 0.05),
        "RightToe": (0.0, 0.0, 0.05),
    }
    return _build(joints, ends)


# SeG-51 rest offsets in centimetres (our own T-pose; the joint names/order and channel
# layout are those of the SeG release, the numbers are not taken from it)
_SEG_FINGERS = {  # finger index -> (base offset from wrist, phalanx lengths)
    0: ((2.5, -1.0, 3.0), (3.5, 3.0)),  # thumb, forward and down
    1: ((9.5, 0.0, 2.5), (4.0, 2.5)),
    2: ((9.8, 0.0, 0.7), (4.5, 2.8)),
    3: ((9.4, 0.0, -1.1), (4.2, 2.6)),
    4: ((8.6, 0.0, -2.8), (3.4, 2.1)),
}
_SEG_TIP = {0: 2.6, 1: 2.2, 2: 2.4, 3: 2.3, 4: 2.0}


def seg51_bvh_header() -> str:
    """HIERARCHY text in the SeG-51 layout (centimetres, Y up, degrees, ZXY rotations).

    51 joints (ROOT + 50), 13 End Sites, root channels ``Xposition Yposition Zposition
    Zrotation Xrotation Yrotation``, all others ``Zrotation Xrotation Yrotation``. Tests
    write SeG-layout files from this, since the real clips may not be redistributed.
    """
    lines: list[str] = ["HIERARCHY"]
    rot = "CHANNELS 3 Zrotation Xrotation Yrotation"

    def fmt(v: Sequence[float]) -> str:
        return " ".join(f"{c:.4f}" for c in v)

    def open_joint(depth: int, kind: str, name: str, off: Sequence[float], channels: str) -> None:
        ind = "\t" * depth
        lines.extend([f"{ind}{kind} {name}", f"{ind}{{", f"{ind}\tOFFSET {fmt(off)}", f"{ind}\t{channels}"])

    def end_site(depth: int, off: Sequence[float]) -> None:
        ind = "\t" * depth
        lines.extend([f"{ind}End Site", f"{ind}{{", f"{ind}\tOFFSET {fmt(off)}", f"{ind}}}"])

    def close(depth: int) -> None:
        lines.append("\t" * depth + "}")

    open_joint(
        0,
        "ROOT",
        "Hips",
        (0.0, 89.5, 0.0),
        "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
    )
    open_joint(1, "JOINT", "Chest", (0.0, 12.0, -1.0), rot)
    open_joint(2, "JOINT", "Chest2", (0.0, 14.0, 0.0), rot)
    # depth 3: neck/head, then the two arms
    open_joint(3, "JOINT", "Neck", (0.0, 22.0, 1.0), rot)
    open_joint(4, "JOINT", "Head", (0.0, 10.0, 2.0), rot)
    end_site(5, (0.0, 17.0, 0.0))
    close(4)
    close(3)
    for side, sx in (("Left", 1.0), ("Right", -1.0)):
        open_joint(3, "JOINT", f"{side}Collar", (3.5 * sx, 17.0, 0.0), rot)
        open_joint(4, "JOINT", f"{side}Shoulder", (15.0 * sx, 0.0, 0.0), rot)
        open_joint(5, "JOINT", f"{side}Elbow", (28.0 * sx, 0.0, 0.0), rot)
        open_joint(6, "JOINT", f"{side}Wrist", (25.0 * sx, 0.0, 0.0), rot)
        for f in range(5):
            base, (l1, l2) = _SEG_FINGERS[f]
            along = (
                np.array([1.0, -0.6, 0.6]) / np.linalg.norm([1.0, -0.6, 0.6])
                if f == 0
                else np.array([1.0, 0, 0])
            )
            d = along * np.array([sx, 1.0, 1.0])
            open_joint(7, "JOINT", f"{side}Finger{f}", (base[0] * sx, base[1], base[2]), rot)
            open_joint(8, "JOINT", f"{side}Finger{f}1", tuple(d * l1), rot)
            open_joint(9, "JOINT", f"{side}Finger{f}2", tuple(d * l2), rot)
            end_site(10, tuple(d * _SEG_TIP[f]))
            close(9)
            close(8)
            close(7)
        close(6)
        close(5)
        close(4)
        close(3)
    close(2)
    close(1)
    for side, sx in (("Left", 1.0), ("Right", -1.0)):
        open_joint(1, "JOINT", f"{side}Hip", (9.0 * sx, -5.0, 0.0), rot)
        open_joint(2, "JOINT", f"{side}Knee", (0.0, -41.0, 0.0), rot)
        open_joint(3, "JOINT", f"{side}Ankle", (0.0, -39.0, 0.0), rot)
        open_joint(4, "JOINT", f"{side}Toe", (0.0, -5.5, 13.0), rot)
        end_site(5, (0.0, 0.0, 5.0))
        close(4)
        close(3)
        close(2)
        close(1)
    close(0)
    return "\n".join(lines) + "\n"


def seg51_skeleton() -> Skeleton:
    """SeG-51 skeleton in metres (parsed from :func:`seg51_bvh_header`, cm -> m)."""
    return Skeleton.from_bvh_header(seg51_bvh_header(), path="<seg51 preset>", scale=0.01)


def upper_body_joints(skeleton: Skeleton, up_axis: int = 1) -> list[str]:
    """Names of the joints above the hips: every joint except the root and the legs.

    A leg is a subtree hanging from a child of the root whose rest offset points down
    (negative along ``up_axis``, Y by default), which holds for BVH/T-pose skeletons
    whatever their joint names.
    """
    exclude = {0}
    for c in skeleton.children[0]:
        if skeleton.offsets[c][up_axis] < 0:
            exclude.add(c)
            exclude.update(skeleton.descendants(c))
    return [n for i, n in enumerate(skeleton.names) if i not in exclude]


def upper_body_indices(skeleton: Skeleton, up_axis: int = 1) -> list[int]:
    """Indices matching :func:`upper_body_joints`."""
    return [skeleton.index(n) for n in upper_body_joints(skeleton, up_axis)]


__all__ = [
    "Skeleton",
    "seg51_bvh_header",
    "seg51_skeleton",
    "synthetic_skeleton",
    "upper_body_indices",
    "upper_body_joints",
]
