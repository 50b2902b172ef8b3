"""The retargeted G1 clip in the authors' formats, beside proact's ``g1_motion.npz``.

``data_prep/retarget_to_g1.py format=...`` writes, for a BVH input:

- ``npz`` (always): ``g1_motion.npz`` with ``motion`` (T,29 :class:`G1MotionFormat`),
  ``angles`` (T,23) and ``root_pos`` (T,3);
- ``csv``: ``g1_motion.csv``, the joint CSV of the authors' retargeter
  (``tools/retargeting/retarget/solver.py`` of ProAct-Official, commit 6b3affcc, read, not
  copied): a header ``frame_idx, floating_base_joint_dof_1..7`` and the 43 joint names of
  their 29-DoF G1 with hands (:data:`CSV_JOINTS`), then one row per frame: the index, the
  floating base's qpos (position m, quaternion w x y z) and every joint angle in radians.
  The robot's hinges carry the clip's angles (the G1-23's 23, or all 29 for ``robot=g1_29dof``);
  the joints it lacks (G1-23: waist roll/pitch, wrist pitch/yaw; both: the hands) are 0. Their
  ``csv2bvh.py`` reads the ``<joint>`` columns;
- ``official_bvh``: ``g1_motion_official.bvh``, the authors' G1-hierarchy BVH
  (:func:`proact.data.official.g1_bvh.write_official_bvh`, their ``hierarchy_g1.bvh`` text
  verbatim).

:func:`read_joint_csv` reads a CSV back (header checked, errors name the file): the round
trip returns the angles exactly (the writer prints Python's shortest repr of each float).
"""

from __future__ import annotations

import csv
import os
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from proact.core.constants import FPS
from proact.data.official.g1_bvh import read_hierarchy_text, write_official_bvh
from proact.errors import ConfigError, DataError
from proact.motion.g1_format import G1_23_JOINTS, G1_29_JOINTS

_ARM = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_roll", "wrist_pitch", "wrist_yaw")
_HAND = ("thumb_0", "thumb_1", "thumb_2", "middle_0", "middle_1", "index_0", "index_1")
_LEG = ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")
#: the joints of the authors' 29-DoF G1 with hands, in its qpos order (after the floating base)
CSV_JOINTS: list[str] = (
    [f"{s}_{j}_joint" for s in ("left", "right") for j in _LEG]
    + ["waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"]
    + [f"{s}_{j}_joint" for s in ("left", "right") for j in (*_ARM, *(f"hand_{h}" for h in _HAND))]
)
CSV_HEADER: list[str] = ["frame_idx"] + [f"floating_base_joint_dof_{i + 1}" for i in range(7)] + CSV_JOINTS
FORMATS = ("npz", "csv", "official_bvh")
#: the authors' hierarchy: $PROACT_OFFICIAL_HIERARCHY, else the shared copy beside the repository
HIERARCHY_ENV = "PROACT_OFFICIAL_HIERARCHY"
DEFAULT_HIERARCHY = (
    Path(__file__).resolve().parents[4] / "shared" / "data" / "official_proact" / "hierarchy_g1.bvh"
)


def parse_formats(spec: Any) -> list[str]:
    """``format=`` -> the formats to write, npz always first: "csv", "npz,official_bvh",
    ``[csv, official_bvh]`` or "all"; ConfigError naming an unknown one."""
    items = spec if isinstance(spec, (list, tuple)) else str(spec or "npz").split(",")
    names = [str(x).strip() for x in items if str(x).strip()]
    if names == ["all"]:
        names = list(FORMATS)
    unknown = [n for n in names if n not in FORMATS]
    if unknown:
        raise ConfigError(f"format: unknown {unknown}; give npz, csv, official_bvh, a comma list or all")
    return ["npz"] + [f for f in FORMATS[1:] if f in names]


def write_joint_csv(path: str | PathLike[str], angles: np.ndarray, root_pos: np.ndarray,
                    root_quat: np.ndarray | None = None) -> Path:  # fmt: skip
    """The authors' joint CSV (module docstring) of (T,23) or (T,29) angles, (T,3) pelvis
    positions and (T,4) pelvis quaternions w x y z (None: upright, the pinned pelvis)."""
    angles, root_pos = np.asarray(angles, dtype=np.float64), np.asarray(root_pos, dtype=np.float64)
    T = len(angles)
    quat = np.tile([1.0, 0, 0, 0], (T, 1)) if root_quat is None else np.asarray(root_quat, dtype=np.float64)
    names = G1_29_JOINTS if angles.shape == (T, 29) else G1_23_JOINTS
    if angles.shape != (T, len(names)) or root_pos.shape != (T, 3) or quat.shape != (T, 4):
        raise ConfigError(
            f"joint CSV: expected (T,23) or (T,29), (T,3), (T,4), got {angles.shape}, "
            f"{root_pos.shape}, {quat.shape}"
        )
    col = {n: i for i, n in enumerate(CSV_JOINTS)}
    joints = np.zeros((T, len(CSV_JOINTS)))
    for k, name in enumerate(names):
        joints[:, col[name]] = angles[:, k]
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with p.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_HEADER)
        for t in range(T):
            w.writerow([t, *(float(v) for v in root_pos[t]), *(float(v) for v in quat[t]),
                        *(float(v) for v in joints[t])])  # fmt: skip
    return p


def read_joint_csv(path: str | PathLike[str]) -> dict[str, np.ndarray]:
    """A joint CSV -> ``angles`` (T,23) in G1_23_JOINTS order, ``root_pos`` (T,3), ``root_quat``
    (T,4), ``extra`` (T,20) the other columns of :data:`CSV_JOINTS` and ``frame_idx`` (T,).
    DataError naming the file for another header, a short row or a non-number."""
    p = Path(path)
    try:
        rows = list(csv.reader(p.read_text().splitlines()))
    except OSError as exc:
        raise DataError(p, f"cannot read the joint CSV: {exc}") from None
    if not rows or rows[0] != CSV_HEADER:
        got = rows[0][:4] if rows else "an empty file"
        raise DataError(p, f"not the authors' joint CSV: the header must be frame_idx, floating_base_joint_dof_1..7, "
                           f"then {len(CSV_JOINTS)} joint names ({CSV_JOINTS[0]}, ...); got {got}...")  # fmt: skip
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:]], dtype=np.float64).reshape(
            -1, len(CSV_HEADER)
        )
    except ValueError as exc:
        raise DataError(p, f"joint CSV rows must hold {len(CSV_HEADER)} numbers each: {exc}") from None
    col = {n: 8 + i for i, n in enumerate(CSV_JOINTS)}
    g1 = [col[n] for n in G1_23_JOINTS]
    return {"frame_idx": data[:, 0].astype(int), "root_pos": data[:, 1:4], "root_quat": data[:, 4:8],
            "angles": data[:, g1], "extra": data[:, [c for c in col.values() if c not in g1]]}  # fmt: skip


def hierarchy_path(spec: Any) -> Path:
    """The authors' ``hierarchy_g1.bvh``: ``spec``, else ``$PROACT_OFFICIAL_HIERARCHY``, else
    the shared copy; ConfigError naming where it looked when it is not there."""
    p = Path(spec or os.environ.get(HIERARCHY_ENV) or DEFAULT_HIERARCHY)
    if not p.is_file():
        raise ConfigError(f"format=official_bvh needs the authors' hierarchy_g1.bvh: {p} does not exist "
                          f"(give hierarchy=<file> or set ${HIERARCHY_ENV})")  # fmt: skip
    return p


def write_outputs(out: Path, formats: list[str], angles: np.ndarray, root_pos: np.ndarray, motion: np.ndarray,
                  root_quat: np.ndarray | None = None, hierarchy: Any = None) -> list[str]:  # fmt: skip
    """Every file of ``formats`` (:func:`parse_formats`) under ``out``; returns their names."""
    out.mkdir(parents=True, exist_ok=True)
    names = []
    if "npz" in formats:
        np.savez(out / "g1_motion.npz", motion=motion, angles=angles, root_pos=root_pos)
        names.append("g1_motion.npz")
    if "csv" in formats:
        names.append(write_joint_csv(out / "g1_motion.csv", angles, root_pos, root_quat).name)
    if "official_bvh" in formats:
        text = read_hierarchy_text(hierarchy_path(hierarchy))
        q, extra = angles, None
        if np.shape(angles)[-1] == len(
            G1_29_JOINTS
        ):  # the 29-DoF hinges the G1-23 lacks go on their channels
            q = np.asarray(angles)[:, [G1_29_JOINTS.index(j) for j in G1_23_JOINTS]]
            extra = {
                j.removesuffix("_joint"): np.asarray(angles)[:, k]
                for k, j in enumerate(G1_29_JOINTS)
                if j not in G1_23_JOINTS
            }
        names.append(
            write_official_bvh(out / "g1_motion_official.bvh", text, q, root_pos, fps=FPS, extra=extra).name
        )
    return names
