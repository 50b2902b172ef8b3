"""Gait-aligned locomotion adapter."""

from __future__ import annotations

import math

import pytest

from proact.robot.locomotion import (
    LocomotionAdapter,
    LocomotionBusy,
    LocomotionCommand,
    LocomotionConfig,
    LocomotionError,
    to_velocity,
)


def test_reference_examples():
    v = to_velocity(LocomotionCommand.move(0.5))
    assert (v.vx, v.vy, v.wz, v.duration, v.cycles) == pytest.approx((0.25, 0, 0, 2.0, 2))
    t = to_velocity(LocomotionCommand.turn(45, "left"))
    assert t.wz == pytest.approx(math.radians(45) / 2.0, abs=1e-4) and t.duration == 2.0
    assert to_velocity(LocomotionCommand.turn(45, "right")).wz < 0
    assert to_velocity(LocomotionCommand.move(0.3, "backward")).vx == pytest.approx(-0.3)
    assert to_velocity(LocomotionCommand.move(0.2, "left")).vy == pytest.approx(0.2)
    i = to_velocity(LocomotionCommand.idle(1.4))
    assert (i.vx, i.wz, i.duration) == (0.0, 0.0, 2.0)


@pytest.mark.parametrize("amount", [0.05, 0.3, 0.31, 1.0, 2.9])
def test_durations_whole_cycles_and_caps(amount):
    cfg = LocomotionConfig(nominal_speed=0.3, max_vx=0.35)
    v = to_velocity(LocomotionCommand.move(amount), cfg)
    assert v.duration == pytest.approx(round(v.duration))
    assert abs(v.vx) <= 0.3 + 1e-9
    assert v.vx * v.duration == pytest.approx(amount)


# one schema: a structurally bad command is refused where it is built, a command outside the
# robot's configured ranges where it is converted; both are LocomotionError
@pytest.mark.parametrize(
    "cmd",
    [
        {"action": "jump", "direction": "forward", "magnitude": 1.0},
        {"action": "move", "direction": "forward", "magnitude": -1.0},
        {"action": "move", "direction": "forward", "magnitude": float("nan")},
        {"action": "move", "direction": "forward", "magnitude": float("inf")},
        {"action": "move", "direction": "forward", "magnitude": 10.0},
        {"action": "move", "direction": "up", "magnitude": 0.5},
        {"action": "move", "direction": "none", "magnitude": 0.5},
        {"action": "move", "direction": "forward", "magnitude": 0.0},
        {"action": "turn", "direction": "left", "magnitude": 270},
        {"action": "turn", "direction": "forward", "magnitude": 30},
        {"action": "move", "direction": "forward", "magnitude": "far"},
        {"action": "idle", "direction": "none", "magnitude": 60},
    ],
)
def test_invalid_commands(cmd):
    with pytest.raises(LocomotionError):
        to_velocity(LocomotionCommand.from_dict(cmd))


def test_config_validation():
    with pytest.raises(LocomotionError):
        LocomotionConfig(nominal_speed=1.0, max_vx=0.8)
    with pytest.raises(LocomotionError):
        LocomotionConfig(policy="maybe")


def test_from_dict_reads_the_planner_schema_only():
    plan_cmd = {
        "action": "turn",
        "direction": "right",
        "magnitude": 90,
        "tracking_target": "door",
        "reasoning": "r",
    }
    c = LocomotionCommand.from_dict(plan_cmd)
    assert to_velocity(c).wz < 0 and c.tracking_target == "door"
    assert LocomotionCommand.from_dict(c) is c
    with pytest.raises(LocomotionError, match="magnitude"):
        LocomotionCommand.from_dict({"action": "move", "direction": "forward"})
    # the robot adapter's old spelling is refused with the field named, never guessed
    with pytest.raises(LocomotionError, match="kind"):
        LocomotionCommand.from_dict({"kind": "turn", "direction": "right", "amount": 90})
    with pytest.raises(LocomotionError, match="must be a dict"):
        LocomotionCommand.from_dict(["turn", 90])


def test_planner_and_robot_share_one_schema():
    from proact.cognitive.plan import BehaviorPlan

    # the plan's locomotion field is the robot's own model, not a look-alike
    assert BehaviorPlan.model_fields["locomotion"].annotation == list[LocomotionCommand]
    plan = BehaviorPlan.model_validate(
        {"locomotion": [{"action": "move", "direction": "forward", "magnitude": 1.0}]}
    )
    assert type(plan.locomotion[0]) is LocomotionCommand
    # an idle of magnitude 0 (what planners write) holds for one gait cycle
    assert to_velocity(LocomotionCommand.idle()).duration == 1.0


def test_phase_alignment_and_no_turn_while_executing():
    ad = LocomotionAdapter()
    ad.submit(LocomotionCommand.turn(45), now=0.3)  # starts at the next boundary, t=1
    assert ad.velocity_at(0.5) == (0.0, 0.0, 0.0)
    assert ad.velocity_at(1.2)[2] > 0
    with pytest.raises(LocomotionBusy):
        ad.submit(LocomotionCommand.turn(30), now=1.5)
    ad.submit(LocomotionCommand.move(0.3), now=1.6)  # queued behind the turn
    assert ad.velocity_at(2.9)[0] == 0.0
    assert ad.velocity_at(3.1)[0] == pytest.approx(0.3)
    assert ad.velocity_at(4.01) == (0.0, 0.0, 0.0)
    starts = [h.start for h in ad.history]
    assert starts == [1.0, 3.0]
    assert len(ad.rejected) == 1
    # after everything finished a new turn is accepted again
    ad.submit(LocomotionCommand.turn(30), now=4.2)
    assert ad.history[-1].start == 5.0


def test_reject_policy_and_queue_limit():
    ad = LocomotionAdapter(LocomotionConfig(policy="reject"))
    ad.submit(LocomotionCommand.move(1.0), now=0.0)
    with pytest.raises(LocomotionBusy):
        ad.submit(LocomotionCommand.move(0.2), now=0.5)
    aq = LocomotionAdapter(LocomotionConfig(max_queue=1))
    aq.submit(LocomotionCommand.move(1.0), now=0.0)
    aq.submit(LocomotionCommand.idle(1), now=0.1)
    with pytest.raises(LocomotionBusy):
        aq.submit(LocomotionCommand.move(0.2), now=0.2)
