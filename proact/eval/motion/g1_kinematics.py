"""Joint positions of G1 motion vectors, for the skeleton-based audio metrics.

:class:`proact.motion.g1_format.G1MotionFormat` holds joint angles only: BeatAlign, speed
correlation and Div_kin need joint positions and a skeleton. :class:`G1Kinematics` adds both
from the G1 MJCF (MuJoCo forward kinematics of the fixed-base robot, pelvis moved to the
motion's root position). The metrics assume Y up (:func:`proact.eval.metrics.kinetic_features`,
:func:`proact.motion.skeleton.upper_body_joints`); the MJCF is Z up, so positions and offsets are
turned by ``(x, y, z) -> (x, z, -y)``, a proper rotation that only relabels the axes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from proact.motion.skeleton import Skeleton
from proact.robot.g1 import g1_23_skeleton, load_g1

#: Z-up world -> the metrics' Y-up frame (rows: new x, y, z)
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


class G1Kinematics:
    """A G1MotionFormat with ``skeleton`` (pelvis + the format robot's 23 or 29 hinge bodies) and
    ``positions``.

    Every other attribute is the wrapped format's, so checkpoints and corpora still compare
    against the plain format.
    """

    def __init__(self, fmt: Any) -> None:
        import mujoco

        self._fmt = fmt
        robot = getattr(fmt, "robot", "g1_23dof")
        sk = g1_23_skeleton(robot)
        self.skeleton = Skeleton(list(sk.names), list(sk.parents), np.asarray(sk.offsets) @ Z_UP_TO_Y_UP.T)
        g = load_g1(floating=False, proxies=False, meshes=False, robot=robot)
        self._g, self._mj = g, mujoco
        m = g.model
        self._bodies = [m.body("pelvis").id] + [int(m.jnt_bodyid[m.joint(n).id]) for n in fmt.joint_names]

    def __getattr__(self, name: str) -> Any:
        return getattr(self._fmt, name)

    def positions(self, x: np.ndarray) -> np.ndarray:
        """``(..., T, J + 6)`` G1 vectors -> ``(..., T, J + 1, 3)`` joint positions (m, Y up)."""
        x = np.asarray(x, np.float64)
        flat = x.reshape(-1, x.shape[-1])
        angles, root = self._fmt.decode(flat)
        m, d = self._g.model, self._mj.MjData(self._g.model)
        out = np.empty((len(flat), len(self._bodies), 3))
        for t in range(len(flat)):
            d.qpos[:] = self._g.qpos_from_joints(angles[t])
            self._mj.mj_kinematics(m, d)
            p = d.xpos[self._bodies]
            out[t] = p - p[0] + root[t]
        return (out @ Z_UP_TO_Y_UP.T).reshape(*x.shape[:-1], len(self._bodies), 3)


__all__ = ["Z_UP_TO_Y_UP", "G1Kinematics"]
