"""Retarget every real BVH file and re-exports of them; write the figures (issues 13 and 27).

    python experiments/retarget_real/run.py [bvh_dir=../shared/data/bvh] [out=outputs/retarget_real]
        [reports=true]

For each file in ``bvh_dir``, with the CLI defaults (``mode=whole_clip``, every limit and
collision avoidance on) and, for comparison, ``mode=causal``: the detected joint map and
axes, the limb-direction check (p95 per limb), the joint check measured on the output
(range / velocity / acceleration violations, self-contact frames:
``proact.robot.retarget.violations``) and the single-core CPU speed of one run.
Re-exports: the PyMO walk (first 8 s) written to BVH with an arms-down + splayed-leg rest,
a Z-up export, ``mixamorig:`` names and all three at once; the CMU walk under Poser/DAZ
names and lower-cased ``mixamorig:`` names; each read back and retargeted with defaults
alone, its angles compared (RMS, rad) with its original's. ``velocity_limits=false`` on
the PyMO walk: the reported velocity violations against a count written out here.
``reports=true`` also runs ``data_prep/retarget_to_g1.py`` on each file. Results:
``out/results.json`` and a markdown table on stdout (pasted into README.md).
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
            "reexport_source": "pymo_AV_8Walk_Meredith.bvh", "reexport_frames": 240,
            "names_source": "pybvh_cmu_12_01_walk.bvh"}  # fmt: skip
LIMBS = ["left_upper_arm", "right_upper_arm", "left_forearm", "right_forearm", "left_thigh", "right_thigh",
         "left_shin", "right_shin"]  # fmt: skip


def retarget_one(sk, rot, root, scale, **kw):
    from proact.robot.retarget import RetargetConfig, Retargeter

    rt = Retargeter(sk, RetargetConfig(source_scale=scale, **kw))
    r = rt.retarget(rot, root)
    lc, jc = r.limb_check(), r.joint_check
    return rt, r, {
        "joint_map": rt.map.name, "axes": f"up {rt.axes.up}, fwd {rt.axes.forward}", "frames": r.frames,
        "limb_p95_deg": {k: round(v["p95_deg"], 1) for k, v in lc["limbs"].items()},
        "worst_p95_deg": round(lc["worst_p95_deg"], 1), "limb_check": lc["verdict"],
        "range_violations": jc["range_violations"], "velocity_violations": jc["velocity_violations"],
        "acc_violations": jc["acc_violations"], "self_contact_frames": jc["self_contact_frames"],
        "max_vel_ratio": round(jc["max_vel_ratio"], 3), "max_acc_rad_s2": round(jc["max_acc_rad_s2"], 1),
        "side_problems": rt.side_problems, "axes_problems": rt.axes_problems,
        "fps_cpu": round(r.frames / r.cpu_seconds), "smooth_iterations": r.smooth_iterations,
    }  # fmt: skip


def _through_bvh(out, name, s, r, p):
    from proact.data.bvh.clip import BVHMotion
    from proact.data.bvh.parse import read_bvh
    from proact.data.bvh.write import write_bvh

    path = out / f"reexport_{name}.bvh"
    write_bvh(path, BVHMotion.from_rotmats(s, r, p, frame_time=1 / 30))
    mm = read_bvh(path)
    return mm.skeleton, mm.local_rotmats(), mm.root_positions()


def _variants(sk, rot, root):
    """The PyMO walk's rest, axes and naming re-exports (issue 13)."""
    from proact.robot.reexport import Y_UP_TO_Z_UP, axis_rotation, change_up, rename, turn_rest

    down = {"LeftArm": axis_rotation("z", -80), "RightArm": axis_rotation("z", 80),
            "LeftUpLeg": axis_rotation("z", 15), "RightUpLeg": axis_rotation("z", -15)}  # fmt: skip
    zdown = {k: Y_UP_TO_Z_UP @ v @ Y_UP_TO_Z_UP.T for k, v in down.items()}
    s4, r4, p4 = turn_rest(*change_up(sk, rot, root, Y_UP_TO_Z_UP), zdown)
    return {"original": (sk, rot, root), "arms_down_splayed_legs": turn_rest(sk, rot, root, down),
            "z_up_forward_y": change_up(sk, rot, root, Y_UP_TO_Z_UP),
            "mixamo_names": (rename(sk, lambda x: "mixamorig:" + x), rot, root),
            "all_three": (rename(s4, lambda x: "mixamorig:" + x), r4, p4)}  # fmt: skip


def _name_variants(sk, rot, root):
    """The CMU walk under Poser/DAZ names and lower-cased Mixamo names (issue 27)."""
    from proact.robot.reexport import rename

    poser = {"Hips": "hip", "LowerBack": "abdomen", "Spine": "abdomen2", "Spine1": "chest", "Neck": "neck",
             "Neck1": "neck1", "Head": "head", "LHipJoint": "lButtock", "RHipJoint": "rButtock"}  # fmt: skip
    for S, s in (("Left", "l"), ("Right", "r")):
        poser |= {f"{S}{a}": f"{s}{b}" for a, b in (("Shoulder", "Collar"), ("Arm", "Shldr"), ("ForeArm", "ForeArm"),
                                                   ("Hand", "Hand"), ("UpLeg", "Thigh"), ("Leg", "Shin"),
                                                   ("Foot", "Foot"), ("ToeBase", "Toe"))}  # fmt: skip
    return {
        "cmu_original": (sk, rot, root),
        "cmu_poser_names": (rename(sk, poser), rot, root),
        "cmu_mixamo_lowercase": (rename(sk, lambda n: "mixamorig:" + n.lower()), rot, root),
    }


def _reexports(out, variants, original):
    rows, angles = {}, {}
    for name, (s, r, p) in variants.items():
        s, r, p = _through_bvh(out, name, s, r, p)
        _, res, rows[name] = retarget_one(s, r, p, 0.01)
        angles[name] = res.angles
    for name in rows:
        rows[name]["rms_rad_vs_original"] = round(
            float(np.sqrt(((angles[name] - angles[original]) ** 2).mean())), 4
        )
    return rows


def _velocity_off(sk, rot, root):
    """velocity_limits=false on a walk: reported vs a count written out here, per mode."""
    out = {}
    for mode in ("whole_clip", "causal"):
        rt, res, row = retarget_one(sk, rot, root, 0.01, velocity_limits=False, mode=mode)
        steps = np.abs(np.diff(res.angles, axis=0)) * 30.0
        out[mode] = {"reported": res.velocity_violations, "measured_here": int((steps > 1.01 * rt.g1.vel_limit).sum()),
                     "max_vel_ratio": row["max_vel_ratio"], "acc_violations": res.acc_violations}  # fmt: skip
    return out


def _table(rows):
    lines = ["| input | map | axes | " + " | ".join(LIMBS) + " | range/vel/acc viol. | contact frames | fps (CPU) | RMS vs orig |",
             "|" + "---|" * (len(LIMBS) + 7)]  # fmt: skip
    for name, r in rows:
        cells = [str(r["limb_p95_deg"].get(limb, "-")) for limb in LIMBS]
        lines.append(f"| {name} | {r['joint_map']} | {r['axes']} | " + " | ".join(cells)
                     + f" | {r['range_violations']}/{r['velocity_violations']}/{r['acc_violations']}"
                     + f" | {r['self_contact_frames']} | {r['fps_cpu']} | {r.get('rms_rad_vs_original', '')} |")  # fmt: skip
    return "\n".join(lines)


def main(argv: list[str]) -> dict:
    from proact.data.bvh.parse import read_bvh
    from proact.errors import DataError
    from proact.robot.retarget.source import at_retarget_fps, auto_source_scale

    a = parse_overrides(argv, DEFAULTS)
    bdir, out = Path(a["bvh_dir"]), Path(a["out"])
    files = sorted(bdir.glob("*.bvh"))
    if not files:
        raise DataError(bdir, "no *.bvh files")
    out.mkdir(parents=True, exist_ok=True)
    rows, causal = {}, {}
    for f in files:
        m = at_retarget_fps(read_bvh(f))
        args = (m.skeleton, m.local_rotmats(), m.root_positions(), auto_source_scale(m.skeleton))
        rows[f.name] = retarget_one(*args)[2]
        causal[f.name] = retarget_one(*args, mode="causal")[2]
        if a["reports"]:
            import importlib.util

            spec = importlib.util.spec_from_file_location("rt2g1", REPO / "data_prep" / "retarget_to_g1.py")
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)
            mod.main([f"bvh={f}", f"out={out / f.stem}", "adversarial=1", "sim_clips=0", "force=true"])
    m = at_retarget_fps(read_bvh(bdir / a["reexport_source"]))
    n = int(a["reexport_frames"])
    walk = (m.skeleton, m.local_rotmats()[:n], m.root_positions()[:n])
    rex = _reexports(out, _variants(*walk), "original")
    c = at_retarget_fps(read_bvh(bdir / a["names_source"]))
    rex |= _reexports(out, _name_variants(c.skeleton, c.local_rotmats(), c.root_positions()), "cmu_original")
    m_full = at_retarget_fps(read_bvh(bdir / a["reexport_source"]))
    doc = {
        "files": rows,
        "files_causal": causal,
        "reexports": rex,
        "velocity_limits_false": _velocity_off(
            m_full.skeleton, m_full.local_rotmats(), m_full.root_positions()
        ),
    }
    (out / "results.json").write_text(json.dumps(doc, indent=1))
    print(_table(list(rows.items()) + [(f"causal: {k}", v) for k, v in causal.items()]
                 + [(f"re-export: {k}", v) for k, v in rex.items()]))  # fmt: skip
    print("\nvelocity_limits=false:", json.dumps(doc["velocity_limits_false"]))
    return doc


if __name__ == "__main__":
    run_cli(main)
