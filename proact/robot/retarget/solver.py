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
from proact.robot.g1 import OPERATING_VEL_FRACTION
from proact.robot.ik_task import TaskRow, stacked_frame_task
from proact.robot.joint_maps import ROBOT_FRAMES
from proact.robot.limbs import bone_directions, limb_direction_errors
from proact.robot.retarget.box_limit import joint_box_limit
from proact.robot.retarget.config import RetargetConfig, RetargetResult
from proact.robot.retarget.geometry import rot_z
from proact.robot.retarget.smooth import SmoothStats, feasible_trajectory
from proact.robot.retarget.source import at_retarget_fps
from proact.robot.retarget.targets import TargetBuilder
from proact.robot.retarget.violations import JointCheck, count_joint_violations


class Retargeter(TargetBuilder):
    """Retarget clips of one source skeleton to the G1 (reuse it across clips)."""

    def __init__(self, skeleton: Any, cfg: RetargetConfig | None = None, mjcf: str | None = None) -> None:
        cfg = cfg or RetargetConfig()
        self.mink = require("mink", "G1 retargeting")
        super().__init__(skeleton, cfg, mjcf)
        if cfg.mode not in ("whole_clip", "causal"):
            raise ConfigError(f"mode must be 'whole_clip' or 'causal', got {cfg.mode!r}")
        self.joint_check = JointCheck.load()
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
                t = mink.FrameTask(
                    f, ROBOT_FRAMES[f][0], position_cost=pc, orientation_cost=oc, lm_damping=1e-2
                )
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
        self._prev_step = np.zeros(self.g1.nj)
        self._align: tuple[float, np.ndarray] | None = None
        self.acc_relaxed = 0
        self.n_lim = self.n_vel = self.n_rep = 0
        self.n_solves = 0  # QP solves (mink.solve_ik calls), relaxations included
        self.frame = 0

    def _step(
        self, tp: np.ndarray, tr: np.ndarray, bounded: bool = True
    ) -> tuple[np.ndarray, float, str, np.ndarray]:
        """Solve one frame from targets (K,3), (K,3,3); post-check; returns the full
        qpos, the smallest proxy distance (m), its pair and the robot frame positions (K,3).
        ``bounded=False``: no velocity or acceleration bound (the whole clip's first pass)."""
        g, cfg = self.g1, self.cfg
        qadr, lo, hi = g.qadr, g.q_lower, g.q_upper
        prev_q = self._prev_q
        box = self.joint_box
        box.lo = box.hi = None
        # the first frame starts from standing
        box.velocity = bounded and cfg.velocity_limits and prev_q is not None
        if bounded and cfg.acc_limit is not None and prev_q is not None:
            # frame step within prev_step +- a dt^2, split over the iterations
            qj_now = prev_q[qadr]
            amax_step = float(cfg.acc_limit) / FPS**2  # change of the per-frame step
            # widened where the joint range ends sooner than the joint can brake,
            # so the box never contradicts the ConfigurationLimit
            m_ = cfg.range_margin
            up, dn = 0.9 * (hi - m_ - qj_now), 0.9 * (lo + m_ - qj_now)
            box.lo = np.minimum(self._prev_step - amax_step, up) / cfg.iterations
            box.hi = np.maximum(self._prev_step + amax_step, dn) / cfg.iterations
        iters = cfg.first_frame_iterations if prev_q is None else cfg.iterations
        self._solve_frame(tp, tr, iters, self.limits)
        return self._post_check(self.config.q.copy(), bounded and cfg.velocity_limits)

    def _post_check(self, q: np.ndarray, velocity: bool) -> tuple[np.ndarray, float, str, np.ndarray]:
        """Accept the full qpos ``q`` as the next output frame: clip it to the joint range,
        its step to ``vmax / 30`` (``velocity``), and pull a frame whose proxies penetrate
        deeper than ``max_penetration`` back towards the previous frame (the standing pose
        for the first) by bisection; every correction is counted. Returns what :meth:`_step` does."""
        g, cfg = self.g1, self.cfg
        qadr, prev_q, data = g.qadr, self._prev_q, self.config.data
        anchor_q = self.q_stand if prev_q is None else prev_q
        qj = q[qadr]
        clipped = np.clip(qj, g.q_lower, g.q_upper)
        self.n_lim += int((np.abs(clipped - qj) > 1e-9).sum())
        qj = clipped
        if prev_q is not None and velocity:
            vstep = g.vel_limit / FPS
            step = np.clip(qj - prev_q[qadr], -vstep, vstep)
            self.n_vel += int((np.abs(prev_q[qadr] + step - qj) > 1e-9).sum())
            qj = prev_q[qadr] + step
        q[qadr] = qj
        if not np.array_equal(q, data.qpos):  # the solver's own state is current otherwise
            self.config.update(q)
        dmin, i = g.closest_pair(data)
        if dmin < -cfg.max_penetration:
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
            raise RetargetError(
                f"expected one frame (J={J},3,3) and (3,), got {rot.shape[1:]} and {root.shape[1:]}"
            )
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

    def retarget(
        self, rotmats: np.ndarray, root_pos: np.ndarray, progress: bool | str = False
    ) -> RetargetResult:
        """(T,J,3,3) local rotations + (T,3) root positions (source units) -> G1 clip.

        ``mode="whole_clip"``: an IK pass with the joint range and collision avoidance only,
        :func:`proact.robot.retarget.smooth.feasible_trajectory` over the whole clip, then
        the post-check on every frame of that trajectory; ``"causal"``: every bound in the
        per-frame IK (what :meth:`step` does). ``progress``: a tqdm bar over frames (a
        string names it)."""
        rotmats = np.asarray(rotmats, dtype=np.float64)
        root_pos = np.asarray(root_pos, dtype=np.float64)
        J = self.skeleton.num_joints
        if rotmats.ndim != 4 or rotmats.shape[1:] != (J, 3, 3) or root_pos.shape != (len(rotmats), 3):
            raise RetargetError(
                f"expected rotations (T,{J},3,3) and root (T,3), got {rotmats.shape} and {root_pos.shape}"
            )
        if len(rotmats) == 0:
            raise RetargetError("source motion has no frames: nothing to retarget")
        if not (np.isfinite(rotmats).all() and np.isfinite(root_pos).all()):
            raise RetargetError("source motion contains NaN/Inf")
        t0, c0 = time.perf_counter(), time.process_time()
        tp, tr = self.targets(rotmats, root_pos)
        frames: Any = range(len(tp))
        if progress:
            from tqdm import tqdm

            frames = tqdm(frames, desc=progress if isinstance(progress, str) else "retarget", unit="frame")
        self.reset()
        whole = self.cfg.mode == "whole_clip"
        rec, jac = self._new_record(len(tp), tp), []
        for t in frames:
            self._keep(rec, t, self._step(tp[t], tr[t], bounded=not whole))
            if whole and self.cfg.limb_metric:
                jac.append(self._limb_jacobians())
        smooth = None
        if whole:
            smooth = self._whole_clip(rec, np.stack(jac) if jac else None)
        e = np.linalg.norm(rec["rpos"][:, self.pos_tracked] - tp[:, self.pos_tracked], axis=2)
        rec["err"], rec["err_max"] = e.mean(axis=1), e.max(axis=1)
        return self._result(rec, tp, time.perf_counter() - t0, time.process_time() - c0, smooth)

    def _limb_jacobians(self) -> np.ndarray:
        """(L,3,23) the derivative of each limb's unit bone direction ``u = b / |b|`` (the
        limbs of :attr:`limb_pairs`, in order) with respect to the joint angles, at the
        solver's current configuration: ``du/dq = (I - u u') (J_child - J_anchor) / |b|``
        with ``J`` MuJoCo's translational Jacobians of the two frames."""
        mujoco, m, d, g = self.mujoco, self.g1.model, self.config.data, self.g1
        if not hasattr(self, "_jac_frames"):
            pairs = np.array(list(self.limb_pairs.values()), dtype=int).reshape(-1, 2)
            uniq, inv = np.unique(pairs, return_inverse=True)
            self._jac_frames = [
                (ROBOT_FRAMES[self.frame_names[k]][0] == "site", self._frame_id(k)) for k in uniq
            ]
            self._jac_pairs = inv.reshape(-1, 2)
            self._jac_buf = np.zeros((len(uniq), 3, m.nv))
        buf = self._jac_buf
        for n, (is_site, i) in enumerate(self._jac_frames):
            (mujoco.mj_jacSite if is_site else mujoco.mj_jacBody)(m, d, buf[n], None, i)
        pos = np.array([(d.site_xpos if s_ else d.xpos)[i] for s_, i in self._jac_frames])
        jp = buf[:, :, g.dadr]
        a, b = self._jac_pairs[:, 0], self._jac_pairs[:, 1]
        bone = pos[b] - pos[a]
        length = np.maximum(np.linalg.norm(bone, axis=1), 1e-9)
        u = bone / length[:, None]
        proj = (np.eye(3) - u[:, :, None] * u[:, None, :]) / length[:, None, None]
        return proj @ (jp[b] - jp[a])

    def _frame_id(self, k: int) -> int:
        f, m = self.frame_names[k], self.g1.model
        return int(m.site(f).id if ROBOT_FRAMES[f][0] == "site" else m.body(f).id)

    def _limb_metric(self, jac: np.ndarray) -> list[tuple[list[int], np.ndarray]]:
        """The whole-clip pass's metric from the limb Jacobians ``jac`` (T,L,3,23): per side and
        chain (arm: shoulder and elbow joints; leg: hip and knee joints), ``H_t = sum over the
        chain's limbs J' J + limb_metric_eps I`` on the chain's joints, so the pass trades one
        joint's lag against another where they move the same bone."""
        names, limbs = self.g1.joint_names, list(self.limb_pairs)
        groups = []
        for side in ("left", "right"):
            for joints, bones in (
                (("shoulder", "elbow"), ("upper_arm", "forearm")),
                (("hip", "knee"), ("thigh", "shin")),
            ):
                cols = [
                    i
                    for i, n in enumerate(names)
                    if n.startswith(side) and any(f"_{j}_" in n for j in joints)
                ]
                rows = [
                    k for k, n in enumerate(limbs) if n.startswith(side) and any(n.endswith(b) for b in bones)
                ]
                if not cols or not rows:
                    continue
                Jg = jac[:, rows][..., cols].reshape(len(jac), -1, len(cols))
                H = np.einsum("tki,tkj->tij", Jg, Jg) + self.cfg.limb_metric_eps * np.eye(len(cols))
                groups.append((cols, H))
        return groups

    def _whole_clip(self, rec: dict[str, Any], jac: np.ndarray | None) -> SmoothStats:
        """The first pass's record -> the output's, in place: the joints replaced by the
        nearest trajectory within the range (less ``range_margin``), ``vel_margin`` x the
        operating velocity and ``acc_limit`` (each bound off when its switch is; the metric
        from the limb Jacobians ``jac`` (T,L,3,23), see :meth:`_limb_metric`), then every
        frame through :meth:`_post_check`."""
        g, cfg = self.g1, self.cfg
        v = cfg.vel_margin * g.vel_limit / FPS if cfg.velocity_limits else None
        a = cfg.vel_margin * cfg.acc_limit / FPS**2 if cfg.acc_limit is not None else None
        lo, hi = g.q_lower + cfg.range_margin, g.q_upper - cfg.range_margin
        metric = self._limb_metric(jac) if jac is not None else None
        qs = rec["qpos"].copy()  # the first pass's; rec is overwritten with the output
        qj, stats = feasible_trajectory(qs[:, g.qadr], lo, hi, v, a, metric=metric, rho=cfg.smooth_rho, tol=cfg.smooth_tol,
                                        max_iter=cfg.smooth_max_iter)  # fmt: skip
        n_solves, counts = self.n_solves, (self.n_lim, self.n_rep)
        self.reset()  # the post-check's counters and history start again on the output
        self.n_solves = n_solves
        self.n_lim, self.n_rep = counts
        # a frame the pass left where the first pass put it, after a frame that also stayed,
        # keeps the first pass's record: the post-check would change nothing (the first pass
        # checked it, the step is within the planned velocity) and FK would give it again
        same = np.abs(qj - qs[:, g.qadr]).max(axis=1) <= 1e-10
        stayed = False
        for t in range(len(qs)):
            if same[t] and (stayed or t == 0):
                self._prev_step = qs[t, g.qadr] - qs[t - 1, g.qadr] if t else self._prev_step
                self._prev_q, self.frame, stayed = qs[t].copy(), self.frame + 1, True
                continue
            q = qs[t].copy()
            q[g.qadr] = qj[t]
            self._keep(rec, t, self._post_check(q, cfg.velocity_limits))
            stayed = bool(same[t]) and np.array_equal(rec["qpos"][t], qs[t])
        return stats

    def _new_record(self, T: int, tp: np.ndarray) -> dict[str, Any]:
        """Per-frame arrays of a clip's output: full qpos, robot frame positions (like ``tp``
        (T,K,3)), pelvis position and rotation, closest proxy distance and pair."""
        return {"qpos": np.zeros((T, self.g1.model.nq)), "rpos": np.zeros_like(tp), "roots": np.zeros((T, 3)),
                "pelvis_rot": np.zeros((T, 3, 3)), "min_d": np.zeros(T), "closest": [""] * T}  # fmt: skip

    def _keep(self, rec: dict[str, Any], t: int, step: tuple[np.ndarray, float, str, np.ndarray]) -> None:
        """Frame ``t`` of the record from a :meth:`_post_check` return (the solver's state is that frame)."""
        rec["qpos"][t], rec["min_d"][t], rec["closest"][t], rec["rpos"][t] = step
        rec["roots"][t] = self.config.data.xpos[self._pelvis_id]
        rec["pelvis_rot"][t] = self._pelvis_rot()

    def _result(self, rec: dict[str, Any], tp: np.ndarray, seconds: float, cpu_seconds: float,
                smooth: SmoothStats | None) -> RetargetResult:  # fmt: skip
        """The clip's :class:`RetargetResult`: violations measured on the output angles by
        :func:`proact.robot.retarget.violations.count_joint_violations`."""
        g, cfg = self.g1, self.cfg
        angles = rec["qpos"][:, g.qadr]
        # the robot's operating limit, not the solver's vel_fraction: a looser solver is counted
        vmax = g.vel_limit_hw * OPERATING_VEL_FRACTION
        check = count_joint_violations(
            angles, g.q_lower, g.q_upper, vmax, FPS, self.joint_check, rec["min_d"]
        )
        return RetargetResult(
            angles=angles, root_pos=rec["roots"], ik_error=rec["err"], ik_error_max=rec["err_max"],
            min_self_distance=rec["min_d"], closest_pair=rec["closest"], limit_clips=self.n_lim,
            velocity_clips=self.n_vel, collision_repairs=self.n_rep,
            limit_violations=check["range_violations"], velocity_violations=check["velocity_violations"],
            collision_frames=check["self_contact_frames"], acc_violations=check["acc_violations"],
            acc_relaxed=self.acc_relaxed, qp_solves=self.n_solves, max_acc=check["max_acc_rad_s2"],
            max_penetration=float(max(0.0, -rec["min_d"].min())), seconds=seconds, cpu_seconds=cpu_seconds,
            target_pos=tp, robot_pos=rec["rpos"], frame_names=list(self.frame_names),
            human_limb_dirs=bone_directions(self.last_human_pos, self.limb_pairs),
            robot_limb_dirs=bone_directions(self._robot_pelvis_frame(rec["rpos"], rec["pelvis_rot"]), self.limb_pairs),
            limb_threshold_deg=cfg.limb_threshold_deg, joint_check=check,
            smooth_iterations=smooth.iterations if smooth else 0, smooth_residual=smooth.residual if smooth else 0.0,
            root_quat=rec["qpos"][:, 3:7].copy() if g.floating else None,
        )  # fmt: skip

    def retarget_vectors(self, x: np.ndarray, motion_format: Any) -> RetargetResult:
        """(T,D) motion vectors of a human :class:`MotionFormat` -> G1 clip."""
        rot, root = motion_format.decode_rotmats(np.asarray(x, dtype=np.float64))
        return self.retarget(rot, root)

    def retarget_bvh(self, motion: Any, progress: bool | str = False) -> RetargetResult:
        """A :class:`proact.data.bvh.BVHMotion` (any frame rate; resampled to 30 fps)."""

        motion = at_retarget_fps(motion)
        return self.retarget(motion.local_rotmats(), motion.root_positions(), progress=progress)
