"""The geometry of one source skeleton mapped onto the G1, and the per-clip IK targets.

The package docstring (:mod:`proact.robot.retarget`) gives the construction: limb frames
from world-space bone directions, trunk frames from the source heading, orientations
relative to the rest bone, the pinned or tracked root."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from proact._lazy import require
from proact.errors import ConfigError, RetargetError
from proact.robot.g1 import G1Model, load_g1
from proact.robot.joint_maps import ROBOT_FRAMES, ResolvedMap
from proact.robot.limbs import limb_pairs
from proact.robot.rest import Axes, axes_problems, axis_change, detect_axes, side_problems
from proact.robot.retarget.config import RetargetConfig
from proact.robot.retarget.geometry import lowpass, rot_z, rotation_between

TRUNK_FRAMES = {"torso_link", "head", "left_shoulder_roll_link", "right_shoulder_roll_link",
                "left_hip_roll_link", "right_hip_roll_link"}  # fmt: skip


class TargetBuilder:
    """One source skeleton mapped onto the G1: the resolved joint map, the source axes,
    the mapped robot frames (ordered anchors first) with their T-pose geometry, and
    :meth:`targets` for a clip. :class:`proact.robot.retarget.Retargeter` solves them."""

    def __init__(self, skeleton: Any, cfg: RetargetConfig, mjcf: str | None = None) -> None:
        self.cfg = cfg
        self.mujoco = require("mujoco", "G1 retargeting")
        if cfg.pelvis not in ("pinned", "tracked"):
            raise ConfigError(f"pelvis must be 'pinned' or 'tracked', got {cfg.pelvis!r}")
        if cfg.limb_frame not in ("pelvis", "heading"):
            raise ConfigError(f"limb_frame must be 'pelvis' or 'heading', got {cfg.limb_frame!r}")
        if cfg.ik_task not in ("bone", "position", "frame"):
            raise ConfigError(f"ik_task must be 'bone', 'position' or 'frame', got {cfg.ik_task!r}")
        if cfg.iterations < 1:
            raise ConfigError("iterations must be >= 1")
        self.skeleton = skeleton
        self.map: ResolvedMap = cfg.resolve(skeleton)
        jmap, hips = self.map.joints, self.map.hip_joints
        self.axes: Axes = detect_axes(skeleton, jmap, hips, cfg.source_up, cfg.source_forward)
        self.C = axis_change(self.axes.up, self.axes.forward)
        # a swapped map or a flipped forward axis puts mapped left joints on the right
        self.side_problems = side_problems(skeleton, self.C, jmap, hips)
        self.axes_problems = axes_problems(skeleton, self.C, jmap)
        self.hips = (skeleton.index(hips[0]), skeleton.index(hips[1]))
        # proxies carry a private collision bit in the IK model: mink filters pairs by
        # contype/conaffinity
        self.g1: G1Model = load_g1(
            mjcf, floating=cfg.pelvis == "tracked", proxies=True, proxy_bits=8, meshes=False,
            vel_fraction=cfg.vel_fraction, robot=cfg.robot,
        )  # fmt: skip
        self._setup_frames(jmap)

    def _robot_tpose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World positions/rotations of the mapped robot frames in a T-pose (FK only:
        the straight elbow is outside the G1's range), and the standing pelvis position."""
        mujoco, g = self.mujoco, self.g1
        m = g.model
        d = mujoco.MjData(m)
        q = np.zeros(g.nj)
        q[g.joint_index("left_shoulder_roll_joint")] = math.pi / 2
        q[g.joint_index("right_shoulder_roll_joint")] = -math.pi / 2
        q[g.joint_index("left_elbow_joint")] = math.pi / 2
        q[g.joint_index("right_elbow_joint")] = math.pi / 2
        d.qpos[:] = g.qpos_from_joints(q)
        mujoco.mj_kinematics(m, d)
        pos, rot = [], []
        for f in self.frame_names:
            if ROBOT_FRAMES[f][0] == "site":
                i = m.site(f).id
                pos.append(d.site_xpos[i].copy())
                rot.append(d.site_xmat[i].reshape(3, 3).copy())
            else:
                i = m.body(f).id
                pos.append(d.xpos[i].copy())
                rot.append(d.xmat[i].reshape(3, 3).copy())
        return np.array(pos), np.array(rot), d.xpos[m.body("pelvis").id].copy()

    def _setup_frames(self, jmap: dict[str, str]) -> None:
        sk = self.skeleton
        if "pelvis" not in jmap:
            raise ConfigError("joint_map must map 'pelvis' (the chain root)")
        # order frames by source depth so anchors come first
        depth = {}
        for i in range(sk.num_joints):
            p, k = sk.parents[i], 0
            while p >= 0:
                p, k = sk.parents[p], k + 1
            depth[i] = k
        names = sorted(jmap, key=lambda f: depth[sk.index(jmap[f])])
        self.frame_names = names
        self.src_idx = np.array([sk.index(jmap[f]) for f in names])
        src_set = {int(j): k for k, j in enumerate(self.src_idx)}
        anchor = []
        for k, j in enumerate(self.src_idx):
            if k == 0:
                anchor.append(-1)
                continue
            p = sk.parents[j]
            while p >= 0 and p not in src_set:
                p = sk.parents[p]
            if p < 0:
                raise RetargetError(
                    f"source joint '{jmap[names[k]]}' is not below the mapped root '{jmap[names[0]]}'"
                )
            anchor.append(src_set[p])
        self.anchor = anchor
        self.src_parent = np.array([max(sk.parents[j], 0) for j in self.src_idx])
        self.r_pos, self.r_rot, self.pelvis0 = self._robot_tpose()
        costs = {f: (ROBOT_FRAMES[f][1], ROBOT_FRAMES[f][2]) for f in names}
        for f, c in self.cfg.costs.items():
            if f not in costs:
                raise ConfigError(f"costs given for unmapped frame {f!r}")
            costs[f] = (float(c[0]), float(c[1]))
        if self.cfg.pelvis == "pinned":
            costs["pelvis"] = (0.0, 0.0)
        self.costs = costs
        rest = sk.rest_positions() @ self.C.T * self.cfg.source_scale  # (J,3) robot axes
        # hip height ratio for the tracked root translation: root above the lowest joint
        src_h = float(rest[self.src_idx[0], 2] - rest[:, 2].min())
        self.height_ratio = self.pelvis0[2] / src_h if src_h > 0.1 else 1.0
        K = len(names)
        self.is_limb = np.array(
            [k > 0 and f not in TRUNK_FRAMES and f != "pelvis" for k, f in enumerate(names)]
        )
        self.src_anchor = np.array([self.src_idx[max(a, 0)] for a in anchor])
        self.seg_len = np.array(
            [np.linalg.norm(self.r_pos[k] - self.r_pos[max(a, 0)]) for k, a in enumerate(anchor)]
        )
        # A_k: the robot's T-pose bone turned onto the source's rest bone, so orientation
        # targets do not assume the source rests in a T-pose
        A = np.broadcast_to(np.eye(3), (K, 3, 3)).copy()
        for kl in np.flatnonzero(self.is_limb):
            A[kl] = rotation_between(
                self.r_pos[kl] - self.r_pos[anchor[kl]], rest[self.src_idx[kl]] - rest[self.src_anchor[kl]]
            )
        self.rest_align = A
        self.r_rot_aligned = A @ self.r_rot
        self.limb_pairs = limb_pairs(names)

    # -- targets ---------------------------------------------------------------------------
    def _alignment(self, rotmats: np.ndarray, root_pos: np.ndarray) -> tuple[float, np.ndarray]:
        """Heading (rad) and root position (robot axes, m) of the first frame."""
        pos = (
            np.einsum("ab,jb->ja", self.C, self.skeleton.fk(rotmats[0], root_pos[0])) * self.cfg.source_scale
        )
        left = pos[self.hips[0]] - pos[self.hips[1]]
        fwd = np.cross(left, np.array([0.0, 0.0, 1.0]))
        return float(np.arctan2(fwd[1], fwd[0])), pos[self.src_idx[0]].copy()

    def targets(
        self, rotmats: np.ndarray, root_pos: np.ndarray, align: tuple[float, np.ndarray] | None = None,
        filtered: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """Robot-frame targets (T,K,3) positions and (T,K,3,3) rotations for a source clip
        of local rotations (T,J,3,3) and root positions (T,3) (source units).

        ``align``: (heading, root position) the tracked pelvis is aligned to (default:
        the clip's first frame)."""
        sk, C, cfg = self.skeleton, self.C, self.cfg
        pos, wrot = sk.fk(rotmats, root_pos, return_rotations=True)
        pos = np.einsum("ab,tjb->tja", C, pos) * cfg.source_scale
        wrot = C @ wrot @ C.T  # (T,J,3,3) rotation relative to rest, in robot axes
        T = len(pos)
        left = pos[:, self.hips[0]] - pos[:, self.hips[1]]
        fwd = np.cross(left, np.array([0.0, 0.0, 1.0]))
        heading = np.arctan2(fwd[:, 1], fwd[:, 0])
        root = pos[:, self.src_idx[0]]
        if align is None:
            align = (float(heading[0]), root[0].copy())
        Rc = self._source_frame_inv(wrot, heading)  # (T,3,3) world -> source pelvis frame
        if cfg.pelvis == "pinned":
            Rh = Rc  # per frame: remove the source pelvis orientation (or its heading)
            wrot = Rh[:, None] @ wrot
            root_t = np.broadcast_to(self.pelvis0, (T, 3)).copy()
        else:
            Rh = np.broadcast_to(rot_z(-align[0]), (T, 3, 3))  # initial-yaw alignment
            wrot = Rh[:, None] @ wrot
            rel = np.einsum("tab,tb->ta", Rh, root - align[1])
            root_t = self.pelvis0 + rel * self.height_ratio
            root_t[:, 2] = self.pelvis0[2] + (root[:, 2] - align[1][2]) * self.height_ratio
        K = len(self.frame_names)
        # human frame positions in its pelvis frame (limb-direction check)
        self.last_human_pos = np.einsum("tab,tkb->tka", Rc, pos[:, self.src_idx] - root[:, None])
        tp = np.zeros((T, K, 3))
        tp[:, 0] = root_t
        for k in range(1, K):
            a = self.anchor[k]
            if self.is_limb[k]:  # world-space bone direction: independent of the rest pose
                u = pos[:, self.src_idx[k]] - pos[:, self.src_anchor[k]]
                u = np.einsum("tab,tb->ta", Rh, u)
                u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)
                tp[:, k] = tp[:, a] + self.seg_len[k] * u
                continue
            seg = self.r_pos[k] - self.r_pos[a]
            R = wrot[:, self.src_parent[k]]
            if cfg.trunk_yaw_only and self.frame_names[k] in TRUNK_FRAMES:
                R = rot_z(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
            tp[:, k] = tp[:, a] + np.einsum("tab,b->ta", R, seg)
        tr = wrot[:, self.src_idx] @ self.r_rot_aligned[None]
        if cfg.filter_cutoff_hz and filtered:
            tp = lowpass(tp, cfg.filter_cutoff_hz)
            # rotations: low-pass the matrix entries, then project back onto SO(3)
            u, _, vt = np.linalg.svd(lowpass(tr, cfg.filter_cutoff_hz))
            fix = np.ones(u.shape[:-1])
            fix[..., -1] = np.sign(np.linalg.det(u @ vt))
            tr = (u * fix[..., None, :]) @ vt
        return tp, tr

    def _source_frame_inv(self, wrot: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """(T,3,3) rotation from robot axes into the source pelvis frame: the inverse of
        the source pelvis joint's world rotation (``limb_frame="pelvis"``; its rest is
        upright and facing forward, as the axes check requires) or of its heading only
        (``"heading"``). ``wrot`` (T,J,3,3) world rotations, ``heading`` (T,) rad."""
        if self.cfg.limb_frame == "heading":
            return rot_z(-heading)
        return np.swapaxes(wrot[:, self.src_idx[0]], -1, -2)

    def _robot_pelvis_frame(self, rp: np.ndarray, R: np.ndarray) -> np.ndarray:
        """Robot frame positions (T,K,3) -> relative to the pelvis, in its frame ``R`` (T,3,3)."""
        return np.einsum("tba,tkb->tka", R, rp - rp[:, :1])
