"""Adversarial arm sweeps (hands crossing the body midline) for collision tests and reports."""

from __future__ import annotations

from typing import Any

import numpy as np

from proact.errors import RetargetError
from proact.motion.rotations import expmap_to_rotmat
from proact.robot.rest import axis_change


def adversarial_motion(
    skeleton: Any, frames: int = 150, seed: int = 0, up: str = "y", forward: str = "z",
    joints: dict[str, str] | None = None,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Arm sweeps that cross the body midline, for collision tests and reports.

        Both upper arms swing forward and across the chest past the other side (so the hands
        and forearms cross each other and pass over the torso), elbows flex, and some frames
        hold the forearm against the belly. The upper-arm and elbow joints come from ``joints``
    (a resolved joint map: robot frame -> source joint), else the names
    ``{Left,Right}{Shoulder,Elbow}``; RetargetError when the skeleton lacks them.
        Returns local rotations (T,J,3,3) and root positions (T,3) in skeleton units.
    """

    rng = np.random.default_rng(seed)
    C = axis_change(up, forward)
    J = skeleton.num_joints
    ex = np.zeros((frames, J, 3))
    t = np.linspace(0.0, 1.0, frames)
    # in robot axes (x fwd, y left, z up), mapped back to source axes with C^T
    for side, sgn in (("Left", 1.0), ("Right", -1.0)):
        phase = rng.uniform(0, 2 * np.pi)
        sweep = 0.5 * (1 - np.cos(2 * np.pi * (1.5 * t) + phase))  # 0..1..0
        yaw = sgn * np.deg2rad(-170) * sweep  # rotate the arm from sideways to across
        drop = np.deg2rad(35) * np.sin(2 * np.pi * 2 * t + phase) * sgn  # up/down wobble
        sh = np.stack([drop, np.zeros(frames), yaw], -1)  # roll about x, yaw about z
        el = np.stack(
            [np.zeros(frames), np.zeros(frames), sgn * np.deg2rad(rng.uniform(40, 110)) * sweep], -1
        )
        s = side.lower()
        names = ((joints or {}).get(f"{s}_shoulder_roll_link", f"{side}Shoulder"),
                 (joints or {}).get(f"{s}_elbow_link", f"{side}Elbow"))  # fmt: skip
        for n in names:
            if n not in skeleton.names:
                raise RetargetError(
                    f"adversarial motion needs the {s} upper arm and elbow; the skeleton has no '{n}'"
                )
        ex[:, skeleton.index(names[0])] = sh @ C  # C^T v per frame
        ex[:, skeleton.index(names[1])] = el @ C
    rot = expmap_to_rotmat(ex)
    root = np.broadcast_to(np.asarray(skeleton.offsets[0], float), (frames, 3)).copy()
    return rot, root
