"""The IK loop: per-frame QP solves on the mapped targets, the post-solve check, the clip result.

See :mod:`proact.robot.retarget` (Solve, Post-solve check) for the tasks and limits."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from proact._lazy import require
from proact.core.constants import FPS
from proact.errors import ConfigError, RetargetError
from proact.motion.rotations import rotmat_to_quat
from proact.robot.ik_task import TaskRow, stacked_frame_task
from proact.robot.joint_maps import ROBOT_FRAMES
from proact.robot.limbs import bone_directions, limb_direction_errors
from proact.robot.retarget.box_limit import joint_box_limit
from proact.robot.retarget.config import RetargetConfig, RetargetResult
from proact.robot.retarget.geometry import rot_z
from proact.robot.retarget.source import at_retarget_fps
from proact.robot.retarget.targets import TargetBuilder


class Retargeter(TargetBuilder):
    """Retarget clips of one source skeleton to the G1 (reuse it across clips)."""

    def __init__(self, skeleton: Any, cfg: RetargetConfig | None = None, mjcf: str | None = None) -> None:
        cfg = cfg or RetargetConfig()
        self.mink = require("mink", "G1 retargeting")
        super().__init__(skeleton, cfg, mjcf)
        self._setup_ik()
        self.reset()

    def _setup_ik(self) -> None:
        mink, g, cfg = self.mink, self.g1, self.cfg
        m = g.model
        self.config = mink.Configuration(m)
        self.tasks: list[Any] = []
        self.task_frames: list[int] = []
        for k, f in enumerate(self.frame_names):
            pc, oc = self.costs[f]
            if pc <= 0 and oc <= 0:
                continue
            if cfg.ik_task == "frame":
                t = mink.FrameTask(f, ROBOT_FRAMES[f][0], position_cost=pc, orientation_cost=oc, lm_damping=1e-2)
                self.tasks.append(t)
            self.task_frames.append(k)
        self.pos_tracked = [k for k in self.task_frames if self.costs[self.frame_names[k]][0] > 0]
        self.stacked = None
        if cfg.ik_task != "frame":
            self._setup_stacked(m)
            self.tasks.append(self.stacked)
        self._is_site = np.array([ROBOT_FRAMES[f][0] == "site" for f in self.frame_names])
        self._site_ids = [m.site(f).id for f in self.frame_names if ROBOT_FRAMES[f][0] == "site"]
        self._body_ids = [m.body(f).id for f in self.frame_names if ROBOT_FRAMES[f][0] != "site"]
        self._pelvis_id = m.body("pelvis").id
        self.posture = mink.PostureTask(m, cost=cfg.posture_cost)
        q0 = g.qpos_from_joints(g.standing_pose(), root_pos=self.pelvis0, root_quat=np.array([1.0, 0, 0, 0]))
        self.q_stand = q0
        self.posture.set_target(q0)
        self.tasks.append(self.posture)
        self.dt = 1.0 / (FPS * cfg.iterations)
        if cfg.acc_limit is not None and cfg.acc_limit <= 0:
            raise ConfigError(f"acc_limit must be > 0 or None, got {cfg.acc_limit}")
        # joint range, velocity and acceleration: one box (see joint_box_limit)
        self.joint_box = joint_box_limit(
            mink, m, g, g.vel_limit * self.dt if cfg.velocity_limits else None, margin=cfg.range_margin
        )
        self.limits: list[Any] = [self.joint_box]
        if cfg.collision_avoidance:
            pairs = [([f"proxy_{a}"], [f"proxy_{b}"]) for a, b in g.proxy_pair_names]
            self.collision = mink.CollisionAvoidanceLimit(
                m, pairs, gain=cfg.collision_gain * self.dt,
                minimum_distance_from_collisions=cfg.min_distance,
                collision_detection_distance=cfg.detection_distance,
            )  # fmt: skip
            self.limits.append(self.collision)
        else:
            self.collision = None

    def _setup_stacked(self, m: Any) -> None:
        """One :func:`proact.robot.ik_task.stacked_frame_task` for every tracked frame:
        limb frames as bone vectors from their anchor (``ik_task="bone"``) or absolute
        positions (``"position"``), the other frames absolute, orientations where costed."""

        def ref(k: int) -> tuple[str, int]:
            f = self.frame_names[k]
            kind = ROBOT_FRAMES[f][0]
            return (kind, m.site(f).id if kind == "site" else m.body(f).id)

        rows, pos_k, pos_a, rot_k = [], [], [], []
        for k in self.task_frames:
            pc, _ = self.costs[self.frame_names[k]]
            if pc > 0:
                as_bone = self.cfg.ik_task == "bone" and self.is_limb[k]
                a = self.anchor[k] if as_bone else -1
                rows.append(TaskRow("bone" if as_bone else "pos", ref(k), pc, ref(a) if as_bone else None))
                pos_k.append(k)
                pos_a.append(a)
        for k in self.task_frames:
            _, oc = self.costs[self.frame_names[k]]
            if oc > 0:
                rows.append(TaskRow("rot", ref(k), oc))
                rot_k.append(k)
        self.stacked = stacked_frame_task(self.mink, self.mujoco, m, rows)
        self._st_pos_k = np.array(pos_k, dtype=int)
        self._st_pos_a = np.array(pos_a, dtype=int)
        self._st_bone = self._st_pos_a >= 0
        self._st_rot_k = np.array(rot_k, dtype=int)

    # -- solving ---------------------------------------------------------------------------
    def _solve_frame(self, tp: np.ndarray, tr: np.ndarray, iterations: int, limits: list[Any]) -> None:

        mink = self.mink
        st = self.stacked
        if st is not None:
            pt = tp[self._st_pos_k]
            if self._st_bone.any():
                pt[self._st_bone] -= tp[self._st_pos_a[self._st_bone]]
            st.pos_target = pt
            st.rot_target = tr[self._st_rot_k]
        else:
            # one vectorised conversion, then assign: SE3.from_rotation_and_translation +
            # set_target's copy cost ~20 % of the frame when done task by task
            k = self.task_frames
            poses = np.concatenate([rotmat_to_quat(tr[k]), tp[k]], axis=1)
            for t, pose in zip(self.tasks[: len(k)], poses, strict=True):  # posture is last
                t.transform_target_to_world = mink.SE3(wxyz_xyz=pose)
        for _ in range(iterations):
            self.n_solves += 1
            try:
                v = mink.solve_ik(
                    self.config, self.tasks, self.dt, self.cfg.solver, damping=self.cfg.damping, limits=limits
                )
            except mink.NoSolutionFound:
                # the acceleration box can contradict a collision bound (a limb arriving
                # fast at its clearance): widen it step by step, drop it last; counted
                box = self.joint_box
                if box.lo is None:
                    raise RetargetError("IK QP infeasible without an acceleration bound") from None
                self.acc_relaxed += 1
                lo, hi = box.lo.copy(), box.hi.copy()
                mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
                v = None
                for widen in (4.0, 16.0):
                    box.lo, box.hi = mid - widen * half, mid + widen * half
                    self.n_solves += 1
                    try:
                        v = mink.solve_ik(self.config, self.tasks, self.dt, self.cfg.solver,
                                          damping=self.cfg.damping, limits=limits)  # fmt: skip
                        break
                    except mink.NoSolutionFound:
                        continue
                if v is None:
                    box.lo = box.hi = None
                    self.n_solves += 1
                    v = mink.solve_ik(self.config, self.tasks, self.dt, self.cfg.solver,
                                      damping=self.cfg.damping, limits=limits)  # fmt: skip
                box.lo, box.hi = lo, hi
            self.config.integrate_inplace(v, self.dt)

    def _frame_positions(self) -> np.ndarray:
        d = self.config.data
        out = np.empty((len(self.frame_names), 3))
        out[self._is_site] = d.site_xpos[self._site_ids]
        out[~self._is_site] = d.xpos[self._body_ids]
        return out

    def reset(self) -> None:
        """Start a new clip/stream: standing pose, no history, counters at zero."""
        self.config.update(self.q_stand.copy())
        self._prev_q: np.ndarray | None = None
        self._prev_step = np.zeros(23)
        self._align: tuple[float, np.ndarray] | None = None
        self.acc_relaxed = 0
        self.n_lim = self.n_vel = self.n_rep = 0
        self.n_solves = 0  # QP solves (mink.solve_ik calls), relaxations included
        self.frame = 0

    def _step(self, tp: np.ndarray, tr: np.ndarray) -> tuple[np.ndarray, float, str, np.ndarray]:
        """Solve one frame from targets (K,3), (K,3,3); post-check; returns the full
        qpos, the smallest proxy distance (m), its pair and the robot frame positions (K,3)."""
        g, cfg = self.g1, self.cfg
        qadr, lo, hi = g.qadr, g.q_lower, g.q_upper
        prev_q = self._prev_q
        data = self.config.data
        anchor_q = self.q_stand if prev_q is None else prev_q
        box = self.joint_box
        box.lo = box.hi = None
        box.velocity = cfg.velocity_limits and prev_q is not None  # the first frame starts from standing
        if cfg.acc_limit is not None:
            if prev_q is not None:  # frame step within prev_step +- a dt^2, split over the iterations
                qj_now = prev_q[qadr]
                amax_step = float(cfg.acc_limit or 0.0) / FPS**2  # change of the per-frame step
                # widened where the joint range ends sooner than the joint can brake,
                # so the box never contradicts the ConfigurationLimit
                m_ = cfg.range_margin
                up, dn = 0.9 * (hi - m_ - qj_now), 0.9 * (lo + m_ - qj_now)
                box.lo = np.minimum(self._prev_step - amax_step, up) / cfg.iterations
                box.hi = np.maximum(self._prev_step + amax_step, dn) / cfg.iterations
        if prev_q is None:
            self._solve_frame(tp, tr, cfg.first_frame_iterations, self.limits)
        else:
            self._solve_frame(tp, tr, cfg.iterations, self.limits)
        q = self.config.q.copy()
        qj = q[qadr]
        clipped = np.clip(qj, lo, hi)
        self.n_lim += int((np.abs(clipped - qj) > 1e-9).sum())
        qj = clipped
        if prev_q is not None and cfg.velocity_limits:
            vstep = g.vel_limit / FPS
            step = np.clip(qj - prev_q[qadr], -vstep, vstep)
            self.n_vel += int((np.abs(prev_q[qadr] + step - qj) > 1e-9).sum())
            qj = prev_q[qadr] + step
        if np.any(qj != q[qadr]):  # the solver's own state is current otherwise
            q[qadr] = qj
            self.config.update(q)
        dmin, i = g.closest_pair(data)
        if dmin < -cfg.max_penetration:
            # bisect back towards the previous frame (the standing pose for the first
            # frame), which was clear
            good, bad = 0.0, 1.0
            for _ in range(12):
                mid = 0.5 * (good + bad)
                qm = q.copy()  # the root keeps its new pose: only relative limb poses collide
                qm[qadr] = anchor_q[qadr] + mid * (qj - anchor_q[qadr])
                self.config.update(qm)
                if g.closest_pair(data)[0] >= -cfg.max_penetration:
                    good = mid
                else:
                    bad = mid
            q = q.copy()
            q[qadr] = anchor_q[qadr] + good * (qj - anchor_q[qadr])
            self.config.update(q)
            dmin, i = g.closest_pair(data)
            self.n_rep += 1
        if prev_q is not None:
            self._prev_step = q[qadr] - prev_q[qadr]
        self._prev_q = q
        self.frame += 1
        return q, dmin, "|".join(g.proxy_pair_names[i]), self._frame_positions()

    def step(self, rotmats: np.ndarray, root_pos: np.ndarray) -> np.ndarray:
        """Streaming use: one frame of local rotations (J,3,3) + root (3,) -> (23,) angles.

        Call :meth:`reset` before a new stream. The tracked-pelvis alignment is fixed on
        the first frame; ``filter_cutoff_hz`` (zero-phase, needs the whole clip) is not
        applied here. ``self.last`` holds the frame's IK error and self-distance.
        """
        rot = np.asarray(rotmats, dtype=np.float64)[None]
        root = np.asarray(root_pos, dtype=np.float64)[None]
        J = self.skeleton.num_joints
        if rot.shape != (1, J, 3, 3) or root.shape != (1, 3):
            raise RetargetError(f"expected one frame (J={J},3,3) and (3,), got {rot.shape[1:]} and {root.shape[1:]}")
        if not (np.isfinite(rot).all() and np.isfinite(root).all()):
            raise RetargetError(f"frame {self.frame}: source motion contains NaN/Inf")
        if self._align is None:
            self._align = self._alignment(rot, root)
        tp, tr = self.targets(rot, root, align=self._align, filtered=False)
        q, dmin, pair, rp = self._step(tp[0], tr[0])
        e = np.linalg.norm(rp[self.pos_tracked] - tp[0, self.pos_tracked], axis=1)
        hd = bone_directions(self.last_human_pos[0], self.limb_pairs)
        rd = bone_directions(self._robot_pelvis_frame(rp[None], self._pelvis_rot()[None])[0], self.limb_pairs)
        self.last = {
            "ik_error": float(e.mean()), "min_self_distance": dmin, "closest_pair": pair,
            "human_limb_dirs": hd, "robot_limb_dirs": rd,
            "limb_errors_deg": {k: float(v[0]) for k, v in limb_direction_errors(hd, rd).items()},
        }  # fmt: skip
        return q[self.g1.qadr].copy()

    def _pelvis_rot(self) -> np.ndarray:
        """(3,3) the robot pelvis's world rotation now (its heading only for ``limb_frame="heading"``)."""
        R = self.config.data.xmat[self._pelvis_id].reshape(3, 3)
        if self.cfg.limb_frame == "heading":
            return rot_z(float(np.arctan2(R[1, 0], R[0, 0])))
        return R.copy()

    def retarget(self, rotmats: np.ndarray, root_pos: np.ndarray, progress: bool | str = False) -> RetargetResult:
        """(T,J,3,3) local rotations + (T,3) root positions (source units) -> G1 clip.

        ``progress``: a tqdm bar over frames (a string names it)."""
        rotmats = np.asarray(rotmats, dtype=np.float64)
        root_pos = np.asarray(root_pos, dtype=np.float64)
        J = self.skeleton.num_joints
        if rotmats.ndim != 4 or rotmats.shape[1:] != (J, 3, 3) or root_pos.shape != (len(rotmats), 3):
            raise RetargetError(f"expected rotations (T,{J},3,3) and root (T,3), got {rotmats.shape} and {root_pos.shape}")
        if len(rotmats) == 0:
            raise RetargetError("source motion has no frames: nothing to retarget")
        if not (np.isfinite(rotmats).all() and np.isfinite(root_pos).all()):
            raise RetargetError("source motion contains NaN/Inf")
        t0, c0 = time.perf_counter(), time.process_time()
        g, cfg = self.g1, self.cfg
        tp, tr = self.targets(rotmats, root_pos)
        T = len(tp)
        lo, hi = g.q_lower, g.q_upper
        angles = np.zeros((T, 23))
        roots = np.zeros((T, 3))
        err = np.zeros(T)
        err_max = np.zeros(T)
        min_d = np.zeros(T)
        closest: list[str] = []
        rpos = np.zeros_like(tp)
        human_pos = self.last_human_pos
        pelvis_rot = np.zeros((T, 3, 3))
        self.reset()
        data = self.config.data
        frames: Any = range(T)
        if progress:
            from tqdm import tqdm

            frames = tqdm(frames, desc=progress if isinstance(progress, str) else "retarget", unit="frame")
        for t in frames:
            q, dmin, pair, rp = self._step(tp[t], tr[t])
            min_d[t] = dmin
            closest.append(pair)
            rpos[t] = rp
            e = np.linalg.norm(rp[self.pos_tracked] - tp[t, self.pos_tracked], axis=1)
            err[t], err_max[t] = e.mean(), e.max()
            angles[t] = q[g.qadr]
            roots[t] = data.xpos[self._pelvis_id]
            pelvis_rot[t] = self._pelvis_rot()
        seconds, cpu_seconds = time.perf_counter() - t0, time.process_time() - c0
        vstep = g.vel_limit / FPS
        lim_v = int(((angles < lo - 1e-9) | (angles > hi + 1e-9)).sum())
        vel_v = int((np.abs(np.diff(angles, axis=0)) > vstep + 1e-9).sum()) if cfg.velocity_limits else 0
        acc = np.abs(np.diff(angles, 2, axis=0)) * FPS**2
        acc_v = int((acc > cfg.acc_limit + 1e-6).sum()) if cfg.acc_limit is not None and T > 2 else 0
        pen = float(max(0.0, -min_d.min()))
        return RetargetResult(
            angles=angles, root_pos=roots, ik_error=err, ik_error_max=err_max, min_self_distance=min_d,
            closest_pair=closest, limit_clips=self.n_lim, velocity_clips=self.n_vel, collision_repairs=self.n_rep,
            limit_violations=lim_v, velocity_violations=vel_v, collision_frames=int((min_d < 0).sum()),
            acc_violations=acc_v, acc_relaxed=self.acc_relaxed, qp_solves=self.n_solves, max_acc=float(acc.max()) if T > 2 else 0.0,
            max_penetration=pen, seconds=seconds, cpu_seconds=cpu_seconds, target_pos=tp, robot_pos=rpos, frame_names=list(self.frame_names),
            human_limb_dirs=bone_directions(human_pos, self.limb_pairs),
            robot_limb_dirs=bone_directions(self._robot_pelvis_frame(rpos, pelvis_rot), self.limb_pairs),
            limb_threshold_deg=cfg.limb_threshold_deg,
        )  # fmt: skip

    def retarget_vectors(self, x: np.ndarray, motion_format: Any) -> RetargetResult:
        """(T,D) motion vectors of a human :class:`MotionFormat` -> G1 clip."""
        rot, root = motion_format.decode_rotmats(np.asarray(x, dtype=np.float64))
        return self.retarget(rot, root)

    def retarget_bvh(self, motion: Any, progress: bool | str = False) -> RetargetResult:
        """A :class:`proact.data.bvh.BVHMotion` (any frame rate; resampled to 30 fps)."""

        motion = at_retarget_fps(motion)
        return self.retarget(motion.local_rotmats(), motion.root_positions(), progress=progress)

