"""The torque-saturation fraction counts the physics steps the simulation really took
(issue 25: ``check.py`` assumed 16 substeps per frame, so ``sim.substeps=`` gave a wrong figure)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from proact.runtime.check import evaluate, reports_of, run_check, thresholds_from
from proact.runtime.session import synthesize_session

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_torque_saturation_fraction_follows_sim_substeps(tmp_path, g1_mjcf) -> None:
    from test_runtime_loop import export_tiny_g1_generator

    from proact.inference import load_generator

    # 100x the motion scale of the tiny model: targets far past the limits, the motors saturate
    wild = export_tiny_g1_generator(tmp_path / "wild.pt", scale=1.0)
    res = run_check(
        load_generator(wild, steps=4),
        synthesize_session(2.0, seed=0),
        tmp_path / "c",
        sim_cfg={"meshes": False, "substeps": 4},
        render=False,
        waive=(
            "locomotion_pos_error",
            "locomotion_yaw_error",
            "move_error",
            "turn_error",
            "gestures",
            "dialogue",
            "locomotion",
            "plans_rejected_or_dropped",
        ),
    )
    robot = res["robot"]
    steps_joints = robot["frames"] * 4 * len(robot["joint_names"])
    row = next(r for r in res["checks"] if r["id"] == "torque_saturation")
    assert res["substeps"] == 4 and robot["torque_saturations"] > 0
    assert row["value"] == pytest.approx(robot["torque_saturations"] / steps_joints)
    # the same counts over twice the substeps are half the fraction: the figure reads the sim's setting
    sim, rt = reports_of(res)
    planted = replace(sim, torque_saturations=1000)
    frac = {
        n: next(
            r["value"]
            for r in evaluate(planted, rt, thresholds_from(None), substeps=n)
            if r["id"] == "torque_saturation"
        )
        for n in (4, 8, 16)
    }
    assert frac[4] == pytest.approx(1000 / steps_joints)
    assert frac[8] == pytest.approx(frac[4] / 2) and frac[16] == pytest.approx(frac[4] / 4)
