"""Skeleton structure, forward kinematics against hand-computed chains, presets."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from proact.errors import MotionError
from proact.motion.rotations import axis_rotmat, expmap_to_rotmat
from proact.motion.skeleton import (
    Skeleton,
    seg51_bvh_header,
    seg51_skeleton,
    synthetic_skeleton,
    upper_body_indices,
    upper_body_joints,
)

RNG = np.random.default_rng(7)
Q = np.pi / 2


def arm() -> Skeleton:
    # shoulder at the root, unit upper arm and forearm along +x
    return Skeleton(["Shoulder", "Elbow", "Wrist"], [-1, 0, 1], [[0, 0, 0], [1, 0, 0], [1, 0, 0]])


def rots(*mats):
    return np.stack(mats)


def test_fk_three_joint_arm_hand_computed():
    sk = arm()
    eye = np.eye(3)
    # rest pose: straight along +x
    np.testing.assert_allclose(sk.fk(rots(eye, eye, eye), np.zeros(3)), [[0, 0, 0], [1, 0, 0], [2, 0, 0]])
    # shoulder turned 90 deg about z: arm points along +y
    rz = axis_rotmat("Z", Q)
    np.testing.assert_allclose(
        sk.fk(rots(rz, eye, eye), np.zeros(3)), [[0, 0, 0], [0, 1, 0], [0, 2, 0]], atol=1e-15
    )
    # plus elbow 90 deg about z: forearm points along -x, wrist at (-1, 1, 0)
    np.testing.assert_allclose(
        sk.fk(rots(rz, rz, eye), np.zeros(3)), [[0, 0, 0], [0, 1, 0], [-1, 1, 0]], atol=1e-15
    )
    # elbow 90 deg about y in the rest pose: forearm along -z; root translated by (0, 2, 3)
    ry = axis_rotmat("Y", Q)
    np.testing.assert_allclose(
        sk.fk(rots(eye, ry, eye), np.array([0.0, 2, 3])), [[0, 2, 3], [1, 2, 3], [1, 2, 2]], atol=1e-15
    )
    # a wrist rotation moves nothing (no child)
    np.testing.assert_allclose(sk.fk(rots(rz, rz, ry), np.zeros(3)), sk.fk(rots(rz, rz, eye), np.zeros(3)))


def test_fk_world_rotations_compose_down_the_chain():
    sk = arm()
    rz, rx = axis_rotmat("Z", Q), axis_rotmat("X", Q)
    pos, world = sk.fk(rots(rz, rx, np.eye(3)), np.zeros(3), return_rotations=True)
    np.testing.assert_allclose(world[2], rz @ rx, atol=1e-15)
    # rx about the elbow's x axis does not move the wrist off the forearm line
    np.testing.assert_allclose(pos[2], [0, 2, 0], atol=1e-15)


def test_fk_is_batched_and_broadcasts_root_positions():
    sk = synthetic_skeleton()
    r = expmap_to_rotmat(RNG.normal(size=(2, 5, 24, 3)) * 0.5)
    p = RNG.normal(size=(2, 5, 3))
    out = sk.fk(r, p)
    assert out.shape == (2, 5, 24, 3)
    np.testing.assert_allclose(out[1, 3], sk.fk(r[1, 3], p[1, 3]))
    # a single root position broadcasts over all frames; translation shifts every joint
    np.testing.assert_allclose(sk.fk(r, np.zeros(3)) + p[..., None, :], out, atol=1e-12)


def test_fk_preserves_bone_lengths():
    sk = seg51_skeleton()
    r = expmap_to_rotmat(RNG.normal(size=(10, 51, 3)))
    pos = sk.fk(r, RNG.normal(size=(10, 3)))
    for j in range(1, 51):
        d = np.linalg.norm(pos[:, j] - pos[:, sk.parents[j]], axis=-1)
        np.testing.assert_allclose(d, np.linalg.norm(sk.offsets[j]), atol=1e-12)


def test_fk_numpy_and_torch_agree_and_torch_is_differentiable():
    sk = synthetic_skeleton()
    e = RNG.normal(size=(3, 24, 3)) * 0.7
    p = RNG.normal(size=(3, 3))
    ref = sk.fk(expmap_to_rotmat(e), p)
    et = torch.tensor(e, requires_grad=True)
    out = sk.fk_torch(expmap_to_rotmat(et), torch.tensor(p))
    np.testing.assert_allclose(out.detach().numpy(), ref, atol=1e-12)
    out32 = sk.fk_torch(
        expmap_to_rotmat(torch.tensor(e, dtype=torch.float32)), torch.tensor(p, dtype=torch.float32)
    )
    np.testing.assert_allclose(out32.numpy(), ref, atol=1e-5)
    out[..., sk.index("LeftWrist"), :].sum().backward()
    g = et.grad.numpy()
    assert np.isfinite(g).all()
    # the wrist depends on its ancestors' rotations only
    assert np.abs(g[:, sk.index("LeftElbow")]).sum() > 0
    assert np.abs(g[:, sk.index("RightElbow")]).sum() == 0
    assert np.abs(g[:, sk.index("LeftWrist")]).sum() == 0
    np.testing.assert_allclose(sk.fk_expmap(e, p), ref, atol=1e-12)


def test_fk_with_per_frame_offsets():
    sk = arm()
    eye = np.broadcast_to(np.eye(3), (2, 3, 3, 3))
    off = np.array([[[0, 0, 0], [1, 0, 0], [1, 0, 0]], [[0, 0, 0], [2, 0, 0], [0, 1, 0]]], float)
    np.testing.assert_allclose(
        sk.fk(eye, np.zeros((2, 3)), offsets=off)[1], [[0, 0, 0], [2, 0, 0], [2, 1, 0]]
    )


def test_fk_shape_errors():
    sk = arm()
    with pytest.raises(MotionError, match=r"\(\.\.\., 3, 3, 3\)"):
        sk.fk(np.zeros((4, 3, 3)), np.zeros(3))
    with pytest.raises(MotionError):
        sk.fk(np.zeros((3, 3, 3)), np.zeros(2))


def test_skeleton_validation():
    with pytest.raises(MotionError, match="root"):
        Skeleton(["a", "b"], [0, -1], np.zeros((2, 3)))
    with pytest.raises(MotionError, match="precede"):
        Skeleton(["a", "b", "c"], [-1, 2, 0], np.zeros((3, 3)))
    with pytest.raises(MotionError, match="duplicate"):
        Skeleton(["a", "a"], [-1, 0], np.zeros((2, 3)))
    with pytest.raises(MotionError, match=r"\(2, 3\)"):
        Skeleton(["a", "b"], [-1, 0], np.zeros((3, 3)))
    with pytest.raises(KeyError, match="Nope"):
        arm().index("Nope")


def test_structure_helpers():
    sk = synthetic_skeleton()
    assert sk.children[sk.index("UpperChest")] == [sk.index(n) for n in ("Neck", "LeftCollar", "RightCollar")]
    assert sk.chain("LeftWrist") == [
        sk.index(n)
        for n in (
            "Hips",
            "Spine",
            "Chest",
            "UpperChest",
            "LeftCollar",
            "LeftShoulder",
            "LeftElbow",
            "LeftWrist",
        )
    ]
    assert sk.descendants("LeftKnee") == [sk.index(n) for n in ("LeftAnkle", "LeftToe")]


def test_subset_composes_offsets_and_keeps_rest_positions():
    sk = synthetic_skeleton()
    keep = ["Chest", "Head", "LeftShoulder", "LeftWrist", "RightWrist", "LeftAnkle"]
    sub = sk.subset(keep)
    assert sub.names == ["Hips"] + keep[:1] + ["Head", "LeftShoulder", "LeftWrist", "RightWrist", "LeftAnkle"]
    full = sk.rest_positions()
    np.testing.assert_allclose(sub.rest_positions(), full[[sk.index(n) for n in sub.names]], atol=1e-12)
    assert sub.parents[sub.index("LeftWrist")] == sub.index("LeftShoulder")


def test_synthetic_skeleton_is_a_plausible_adult_t_pose():
    sk = synthetic_skeleton()
    assert sk.num_joints == 24
    for n in ("Hips", "Spine", "Chest", "Neck", "Head"):
        assert n in sk
    for side in ("Left", "Right"):
        for n in ("Collar", "Shoulder", "Elbow", "Wrist", "Hand", "Hip", "Knee", "Ankle", "Toe"):
            assert side + n in sk
    p = {n: sk.rest_positions()[i] for i, n in enumerate(sk.names)}
    y = {n: v[1] for n, v in p.items()}
    assert y["Head"] > y["Neck"] > y["LeftShoulder"] > y["Hips"] > y["LeftKnee"] > y["LeftAnkle"] > 0
    top = y["Head"] + sk.end_sites[sk.index("Head")][1]
    assert 1.6 < top < 1.9  # metres, adult height
    assert p["LeftWrist"][0] > 0.5 > -0.5 > p["RightWrist"][0]  # left is +x, arms out
    assert abs(y["LeftWrist"] - y["LeftShoulder"]) < 1e-9  # T-pose: arms horizontal
    span = p["LeftHand"][0] - p["RightHand"][0] + 2 * 0.09
    assert abs(span - top) < 0.15  # arm span ~ height
    np.testing.assert_allclose(p["LeftElbow"] * [-1, 1, 1], p["RightElbow"])  # symmetric


def test_seg51_skeleton_matches_the_reference_layout():
    sk = seg51_skeleton()
    assert sk.num_joints == 51
    fingers = [f"Finger{f}{s}" for f in range(5) for s in ("", "1", "2")]
    arm_names = ["Collar", "Shoulder", "Elbow", "Wrist"]
    expected = (
        ["Hips", "Chest", "Chest2", "Neck", "Head"]
        + ["Left" + n for n in arm_names + fingers]
        + ["Right" + n for n in arm_names + fingers]
        + ["Left" + n for n in ("Hip", "Knee", "Ankle", "Toe")]
        + ["Right" + n for n in ("Hip", "Knee", "Ankle", "Toe")]
    )
    assert sk.names == expected
    assert len(sk.end_sites) == 13
    assert sk.rest_positions()[0][1] == pytest.approx(0.895)  # 89.5 cm in the header
    header = seg51_bvh_header()
    assert header.count("End Site") == 13
    assert header.count("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation") == 1
    assert header.count("CHANNELS 3 Zrotation Xrotation Yrotation") == 50
    assert sk.parents[sk.index("LeftFinger22")] == sk.index("LeftFinger21")
    assert sk.parents[sk.index("LeftFinger2")] == sk.index("LeftWrist")


def test_upper_body_joints_excludes_root_and_legs():
    for sk in (synthetic_skeleton(), seg51_skeleton()):
        up = upper_body_joints(sk)
        assert "Hips" not in up and "Head" in up and "LeftWrist" in up and "RightElbow" in up
        assert not any(k in n for n in up for k in ("Hip", "Knee", "Ankle", "Toe"))
        assert upper_body_indices(sk) == [sk.index(n) for n in up]
    assert len(upper_body_joints(seg51_skeleton())) == 51 - 1 - 8


def test_gradcheck_fk_torch_through_expmaps():
    sk = arm()
    off = torch.tensor([[0.0, 0, 0], [1, 0, 0], [1, 0, 0]], dtype=torch.float64)

    def f(e, p):
        return sk.fk_torch(expmap_to_rotmat(e), p, offsets=off)

    e = torch.tensor(RNG.normal(size=(2, 3, 3)), dtype=torch.float64, requires_grad=True)
    p = torch.tensor(RNG.normal(size=(2, 3)), dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(f, (e, p), eps=1e-6, atol=1e-7)


def test_motion_core_runs_without_the_data_layer():
    """The skeleton presets (parsed from BVH text), FK, the motion format and its
    serialisation load nothing from proact.data (or any layer above motion and core), in a fresh
    interpreter where no other test could have imported it already."""
    import ast
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "from proact.motion.representation import MotionFormat\n"
        "from proact.motion.skeleton import Skeleton, seg51_bvh_header, seg51_skeleton\n"
        "sk = seg51_skeleton()\n"
        "assert Skeleton.from_bvh_header(seg51_bvh_header(), scale=0.01) == sk\n"
        "fmt = MotionFormat.from_dict(MotionFormat(sk, 'seg').to_dict())\n"
        "x = np.zeros((2, fmt.dim))\n"
        "assert fmt.positions(x).shape == (2, 51, 3)\n"
        "assert sk.fk_expmap(np.zeros((2, 51, 3)), np.zeros((2, 3))).shape == (2, 51, 3)\n"
        "print(sorted(m for m in sys.modules if m.startswith('proact.') and not m.startswith('proact.motion')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    loaded = ast.literal_eval(out.strip())
    # issue 17: the motion layer stands on the core layer (constants, export format) and errors only
    assert [m for m in loaded if m != "proact.errors" and m.split(".")[:2] != ["proact", "core"]] == [], out
    assert "proact.errors" in loaded, out
