"""The per-joint box (range, velocity, acceleration) as one mink limit."""

from __future__ import annotations

from typing import Any

import numpy as np

from proact.robot.g1 import G1Model


def joint_box_limit(
    mink: Any, model: Any, g: G1Model, vstep: np.ndarray | None, gain: float = 0.95, margin: float = 0.0,
) -> Any:  # fmt: skip
    """One mink Limit for the three per-joint boxes on a solve's displacement ``dq``:

    - joint range, as mink's ConfigurationLimit (same ``gain``):
      ``gain (q_lower - q) <= dq <= gain (q_upper - q)``;
    - velocity, as mink's VelocityLimit: ``|dq| <= vstep`` (``vstep`` (23,) = vmax dt;
      None or ``velocity = False``: off);
    - acceleration: ``lo <= dq <= hi`` (set per frame; None: off).

    The range is narrowed by ``margin`` (rad) on both ends.

    Their intersection is one box, so the QP gets 2 x 23 rows instead of 6 x 23 and three
    Python limit evaluations become one (the same feasible set)."""
    from mink.limits.limit import Constraint

    dadr, qadr = g.dadr, g.qadr
    P = np.eye(model.nv)[dadr]
    G = np.vstack([P, -P])
    lower, upper = g.q_lower + margin, g.q_upper - margin

    class JointBoxLimit(mink.Limit):
        def __init__(self) -> None:
            self.lo: np.ndarray | None = None
            self.hi: np.ndarray | None = None
            self.velocity = vstep is not None

        def compute_qp_inequalities(self, configuration: Any, dt: float) -> Any:
            q = configuration.q[qadr]
            lo, hi = gain * (lower - q), gain * (upper - q)
            if self.velocity and vstep is not None:
                lo, hi = np.maximum(lo, -vstep), np.minimum(hi, vstep)
            if self.lo is not None and self.hi is not None:
                lo, hi = np.maximum(lo, self.lo), np.minimum(hi, self.hi)
            return Constraint(G=G, h=np.concatenate([hi, -lo]))

    return JointBoxLimit()
