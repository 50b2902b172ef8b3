"""Retarget every real BVH file and re-exports of one motion; write the figures.

    python experiments/retarget_real/run.py [bvh_dir=../shared/data/bvh] [out=outputs/retarget_real]
        [reports=true]

For each file in ``bvh_dir``: the detected joint map and axes, the limb-direction check
(p95 per limb), limit/velocity violations, self-contact frames and single-core CPU speed.
Re-exports: one motion (the PyMO walk, its first 8 s) written to BVH files here with an
arms-down + splayed-leg rest, a Z-up export, Mixamo ``mixamorig:`` names, and all three
at once; their robot joint angles are compared (RMS, rad) with the original's.
``reports=true`` also runs ``data_prep/retarget_to_g1.py`` on each file (full report with
the side-by-side render) under ``out``. Results: ``out/results.json`` and a markdown
table on stdout (pasted into README.md).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from proact.cli import parse_overrides, run_cli  # noqa: E402

DEFAULTS = {"bvh_dir": str(REPO.parent / "shared" / "data" / "bvh"), "out": "outputs/retarget_real", "reports": True,
            "reexport_source": "pymo_AV_8Walk_Meredith.bvh", "reexport_frames": 240}  # fmt: skip


def retarget_one(sk, rot, root, scale):
    from proact.robot.retarget import RetargetConfig, Retargeter

    rt = Retargeter(sk, RetargetConfig(source_scale=scale))
    r = rt.retarget(rot, root)
    lc = r.limb_check()
    return r, {
        "joint_map": rt.map.name, "axes": f"up {rt.axes.up}, fwd {rt.axes.forward}", "frames": r.frames,
        "limb_p95_deg": {k: round(v["p95_deg"], 1) for k, v in lc["limbs"].items()},
        "worst_p95_deg": round(lc["worst_p95_deg"], 1), "limb_check": lc["verdict"],
        "limit_violations": r.limit_violations, "velocity_violations": r.velocity_violations,
        "self_contact_frames": r.collision_frames, "side_problems": rt.side_problems,
        "axes_problems": rt.axes_problems, "fps_cpu": round(r.frames / r.cpu_seconds),
    }  # fmt: skip


def main(argv: list[str]) -> dict:
    from proact.data.bvh.clip import BVHMotion
    from proact.data.bvh.convert import resample
    from proact.data.bvh.parse import read_bvh
    from proact.data.bvh.write import write_bvh
    from proact.errors import DataError
    from proact.robot.reexport import Y_UP_TO_Z_UP, axis_rotation, change_up, rename, turn_rest

    a = parse_overrides(argv, DEFAULTS)
    bdir, out = Path(a["bvh_dir"]), Path(a["out"])
    files = sorted(bdir.glob("*.bvh"))
    if not files:
        raise DataError(bdir, "no *.bvh files")
    out.mkdir(parents=True, exist_ok=True)
    rows: dict[str, dict] = {}
    for f in files:
        m = resample(read_bvh(f), 30)
        scale = 0.01 if float(np.ptp(m.skeleton.rest_positions(), axis=0).max()) > 5.0 else 1.0
        _, rows[f.name] = retarget_one(m.skeleton, m.local_rotmats(), m.root_positions(), scale)
        if a["reports"]:
            import importlib.util

            spec = importlib.util.spec_from_file_location("rt2g1", REPO / "data_prep" / "retarget_to_g1.py")
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)
            mod.main([f"bvh={f}", f"out={out / f.stem}", "adversarial=1", "sim_clips=0", "force=true"])
    # re-exports of one motion, each written to BVH and read back
    m = resample(read_bvh(bdir / a["reexport_source"]), 30)
    n = int(a["reexport_frames"])
    sk, rot, root = m.skeleton, m.local_rotmats()[:n], m.root_positions()[:n]
    down = {"LeftArm": axis_rotation("z", -80), "RightArm": axis_rotation("z", 80),
            "LeftUpLeg": axis_rotation("z", 15), "RightUpLeg": axis_rotation("z", -15)}  # fmt: skip
    zdown = {k: Y_UP_TO_Z_UP @ v @ Y_UP_TO_Z_UP.T for k, v in down.items()}
    s4, r4, p4 = turn_rest(*change_up(sk, rot, root, Y_UP_TO_Z_UP), zdown)
    variants = {"original": (sk, rot, root), "arms_down_splayed_legs": turn_rest(sk, rot, root, down),
                "z_up_forward_y": change_up(sk, rot, root, Y_UP_TO_Z_UP),
                "mixamo_names": (rename(sk, lambda x: "mixamorig:" + x), rot, root),
                "all_three": (rename(s4, lambda x: "mixamorig:" + x), r4, p4)}  # fmt: skip
    angles, rex = {}, {}
    for name, (s, r, p) in variants.items():
        path = out / f"reexport_{name}.bvh"
        write_bvh(path, BVHMotion.from_rotmats(s, r, p, frame_time=1 / 30))
        mm = read_bvh(path)
        res, rex[name] = retarget_one(mm.skeleton, mm.local_rotmats(), mm.root_positions(), 0.01)
        angles[name] = res.angles
    for name in rex:
        rex[name]["rms_rad_vs_original"] = round(float(np.sqrt(((angles[name] - angles["original"]) ** 2).mean())), 4)
    doc = {"files": rows, "reexports": rex}
    (out / "results.json").write_text(json.dumps(doc, indent=1))
    limbs = ["left_upper_arm", "right_upper_arm", "left_forearm", "right_forearm", "left_thigh", "right_thigh",
             "left_shin", "right_shin"]  # fmt: skip
    print("| input | map | axes | " + " | ".join(limbs) + " | lim/vel viol. | contact frames | fps (CPU) | RMS vs orig |")
    print("|" + "---|" * (len(limbs) + 7))
    for name, r in list(rows.items()) + [(f"re-export: {k}", v) for k, v in rex.items()]:
        cells = [str(r["limb_p95_deg"].get(limb, "-")) for limb in limbs]
        print(f"| {name} | {r['joint_map']} | {r['axes']} | " + " | ".join(cells)
              + f" | {r['limit_violations']}/{r['velocity_violations']} | {r['self_contact_frames']} | {r['fps_cpu']}"
              + f" | {r.get('rms_rad_vs_original', '')} |")  # fmt: skip
    return doc


if __name__ == "__main__":
    run_cli(main)
