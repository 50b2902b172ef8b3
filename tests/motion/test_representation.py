"""Rotation conversions, MotionFormat and NormStats.

scipy's Rotation is an independent implementation, used as the reference where it applies.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from proact.errors import DataError, MotionError
from proact.motion import representation as rep
from proact.motion import rotations as rt
from proact.motion.skeleton import seg51_skeleton, synthetic_skeleton

RNG = np.random.default_rng(1234)


def random_expmaps(n: int) -> np.ndarray:
    axis = RNG.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    return axis * RNG.uniform(0.0, np.pi * 0.999, size=(n, 1))


# ---------------------------------------------------------------- exp-map / rotmat
def test_expmap_to_rotmat_matches_scipy_and_is_orthonormal():
    v = random_expmaps(200)
    r = rt.expmap_to_rotmat(v)
    np.testing.assert_allclose(r, Rotation.from_rotvec(v).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)


def test_quarter_turn_about_z_maps_x_to_y():
    r = rt.expmap_to_rotmat(np.array([0.0, 0.0, np.pi / 2]))
    np.testing.assert_allclose(r @ np.array([1.0, 0, 0]), [0.0, 1.0, 0.0], atol=1e-15)


def test_expmap_round_trip_batched_leading_dims():
    v = random_expmaps(60).reshape(3, 4, 5, 3)
    back = rt.rotmat_to_expmap(rt.expmap_to_rotmat(v))
    assert back.shape == (3, 4, 5, 3)
    np.testing.assert_allclose(back, v, atol=1e-10)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-9, 1e-6, 1e-4, 1.0, np.pi - 1e-3, np.pi - 1e-7])
def test_expmap_round_trip_edge_angles(angle):
    axis = np.array([0.3, -0.5, 0.8])
    axis /= np.linalg.norm(axis)
    v = axis * angle
    r = rt.expmap_to_rotmat(v)
    np.testing.assert_allclose(r, Rotation.from_rotvec(v).as_matrix(), atol=1e-14)
    back = rt.rotmat_to_expmap(r)
    # near pi the rotation matrix itself only fixes the angle to ~sqrt(eps) relative
    np.testing.assert_allclose(back, v, atol=1e-15 + 1e-7 * angle, rtol=0)
    np.testing.assert_allclose(rt.expmap_to_rotmat(back), r, atol=1e-14)


def test_rotmat_to_expmap_at_exactly_pi_gives_the_axis_up_to_sign():
    for axis in (
        np.array([1.0, 0, 0]),
        np.array([0, 1.0, 0]),
        np.array([0, 0, 1.0]),
        np.array([1.0, 1.0, 1.0]) / np.sqrt(3),
        np.array([0.6, -0.8, 0.0]),
    ):
        r = 2 * np.outer(axis, axis) - np.eye(3)  # exactly a half turn
        v = rt.rotmat_to_expmap(r)
        assert np.isclose(np.linalg.norm(v), np.pi, atol=1e-12)
        assert np.isclose(abs(v @ axis), np.pi, atol=1e-12)
        np.testing.assert_allclose(rt.expmap_to_rotmat(v), r, atol=1e-12)


def test_torch_matches_numpy_in_float32_and_float64():
    v = random_expmaps(50)
    for dt in (torch.float32, torch.float64):
        t = torch.tensor(v, dtype=dt)
        r = rt.expmap_to_rotmat(t)
        assert isinstance(r, torch.Tensor) and r.dtype == dt
        tol = 1e-5 if dt == torch.float32 else 1e-12
        np.testing.assert_allclose(r.numpy(), rt.expmap_to_rotmat(v), atol=tol)
        np.testing.assert_allclose(rt.rotmat_to_expmap(r).numpy(), v, atol=tol * 10)


def test_gradcheck_expmap_to_rotmat_including_tiny_angles():
    for scale in (1.0, 1e-3, 1e-9, 0.0):
        v = torch.tensor(RNG.normal(size=(4, 3)) * scale, dtype=torch.float64, requires_grad=True)
        assert torch.autograd.gradcheck(rt.expmap_to_rotmat, (v,), eps=1e-6, atol=1e-7)


def test_gradcheck_quaternion_and_log_maps():
    v = torch.tensor(random_expmaps(4) * 0.9, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(rt.expmap_to_quat, (v,), eps=1e-6, atol=1e-7)
    r = rt.expmap_to_rotmat(torch.tensor(random_expmaps(4) * 0.9, dtype=torch.float64)).requires_grad_(True)
    assert torch.autograd.gradcheck(rt.rotmat_to_expmap, (r,), eps=1e-6, atol=1e-6)
    small = torch.tensor(RNG.normal(size=(3, 3)) * 1e-8, dtype=torch.float64)
    q = rt.expmap_to_quat(small).requires_grad_(True)
    assert torch.autograd.gradcheck(rt.quat_to_expmap, (q,), eps=1e-9, atol=1e-6)


def test_zero_angle_gradient_is_finite_and_exact():
    v = torch.zeros(3, dtype=torch.float64, requires_grad=True)
    r = rt.expmap_to_rotmat(v)
    (r[1, 0]).backward()  # d R_10 / d v_z = 1 at the identity (R ~ I + skew(v))
    assert torch.isfinite(v.grad).all()
    np.testing.assert_allclose(v.grad.numpy(), [0.0, 0.0, 1.0], atol=1e-12)


# ---------------------------------------------------------------- quaternions
def test_quaternion_conversions_match_scipy():
    v = random_expmaps(100)
    q = rt.expmap_to_quat(v)
    sq = Rotation.from_rotvec(v).as_quat()  # scipy is xyzw
    sq = np.concatenate([sq[:, 3:], sq[:, :3]], -1)
    sq *= np.sign(sq[:, :1])
    np.testing.assert_allclose(q, sq, atol=1e-12)
    np.testing.assert_allclose(rt.rotmat_to_quat(rt.expmap_to_rotmat(v)), q, atol=1e-12)
    np.testing.assert_allclose(rt.quat_to_rotmat(q), rt.expmap_to_rotmat(v), atol=1e-12)
    np.testing.assert_allclose(rt.quat_to_expmap(q), v, atol=1e-10)


def test_rotmat_to_quat_is_robust_for_every_pivot_branch():
    # half turns about each axis force each of Shepperd's four branches
    for r in [np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])]:
        q = rt.rotmat_to_quat(r)
        np.testing.assert_allclose(rt.quat_to_rotmat(q), r, atol=1e-15)
        assert q[0] >= 0


def test_quat_mul_composes_like_matrices_and_rotate_matches():
    a, b = random_expmaps(20), random_expmaps(20)
    qa, qb = rt.expmap_to_quat(a), rt.expmap_to_quat(b)
    ra, rb = rt.expmap_to_rotmat(a), rt.expmap_to_rotmat(b)
    np.testing.assert_allclose(rt.quat_to_rotmat(rt.quat_mul(qa, qb)), ra @ rb, atol=1e-12)
    vec = RNG.normal(size=(20, 3))
    np.testing.assert_allclose(rt.quat_rotate(qa, vec), np.einsum("nij,nj->ni", ra, vec), atol=1e-12)
    np.testing.assert_allclose(
        rt.quat_mul(qa, rt.quat_conj(qa)), np.tile([1.0, 0, 0, 0], (20, 1)), atol=1e-12
    )


def test_slerp_follows_the_geodesic_and_takes_the_short_arc():
    axis = np.array([0.0, 0.6, 0.8])
    q0 = rt.expmap_to_quat(np.zeros(3))
    q1 = rt.expmap_to_quat(axis * 2.0)
    for t in (0.0, 0.25, 0.5, 1.0):
        np.testing.assert_allclose(rt.quat_slerp(q0, q1, t), rt.expmap_to_quat(axis * 2.0 * t), atol=1e-12)
    # -q1 is the same rotation: slerp must not go the long way round
    np.testing.assert_allclose(rt.quat_slerp(q0, -q1, 0.5), rt.expmap_to_quat(axis * 1.0), atol=1e-12)
    # nearly identical inputs fall back to nlerp without NaN
    q2 = rt.expmap_to_quat(axis * 1e-9)
    assert np.isfinite(rt.quat_slerp(q0, q2, 0.5)).all()
    # batched t and torch
    ts = np.array([0.1, 0.9])
    out = rt.quat_slerp(np.stack([q0, q0]), np.stack([q1, q1]), ts)
    np.testing.assert_allclose(out[1], rt.expmap_to_quat(axis * 1.8), atol=1e-12)
    tq = rt.quat_slerp(torch.tensor(q0), torch.tensor(q1), 0.5)
    np.testing.assert_allclose(tq.numpy(), rt.expmap_to_quat(axis), atol=1e-12)


# ---------------------------------------------------------------- Euler
@pytest.mark.parametrize("order", rt.EULER_ORDERS)
def test_euler_all_orders_match_scipy_and_round_trip(order):
    ang = RNG.uniform(-np.pi, np.pi, size=(100, 3))
    ang[:, 1] = RNG.uniform(-np.pi / 2 + 0.01, np.pi / 2 - 0.01, size=100)
    r = rt.euler_to_rotmat(ang, order)
    # scipy: upper-case sequence = intrinsic, which is the BVH convention
    np.testing.assert_allclose(r, Rotation.from_euler(order, ang).as_matrix(), atol=1e-12)
    back = rt.rotmat_to_euler(r, order)
    np.testing.assert_allclose(back, ang, atol=1e-10)
    deg = rt.rotmat_to_euler(r, order, degrees=True)
    np.testing.assert_allclose(rt.euler_to_rotmat(deg, order, degrees=True), r, atol=1e-12)
    tr = rt.rotmat_to_euler(torch.tensor(r), order)
    np.testing.assert_allclose(tr.numpy(), back, atol=1e-10)


@pytest.mark.parametrize("order", rt.EULER_ORDERS)
def test_euler_gimbal_lock_still_reproduces_the_rotation(order):
    for mid in (np.pi / 2, -np.pi / 2):
        ang = np.array([0.7, mid, -0.4])
        r = rt.euler_to_rotmat(ang, order)
        back = rt.rotmat_to_euler(r, order)
        assert np.isfinite(back).all()
        np.testing.assert_allclose(rt.euler_to_rotmat(back, order), r, atol=1e-7)


def test_bvh_channel_order_means_intrinsic_product():
    a = np.deg2rad([30.0, 20.0, 10.0])
    expected = rt.axis_rotmat("Z", a[0]) @ rt.axis_rotmat("X", a[1]) @ rt.axis_rotmat("Y", a[2])
    np.testing.assert_allclose(rt.euler_to_rotmat(a, "ZXY"), expected, atol=1e-15)
    with pytest.raises(ValueError, match="order"):
        rt.euler_to_rotmat(a, "ZZY")


# ---------------------------------------------------------------- continuity
def test_unwrap_expmap_removes_2pi_flips_without_changing_rotations():
    angles = np.linspace(0.0, 3.0 * np.pi, 91)
    axis = np.array([0.0, 0.0, 1.0])
    v = rt.rotmat_to_expmap(rt.expmap_to_rotmat(angles[:, None] * axis))  # wrapped to [0, pi]
    assert np.abs(np.diff(v, axis=0)).max() > 3.0  # the converter's output jumps
    u = rt.unwrap_expmap(v, axis=0)
    assert np.abs(np.diff(u, axis=0)).max() < 0.2
    np.testing.assert_allclose(u[:, 2], angles, atol=1e-9)
    np.testing.assert_allclose(rt.expmap_to_rotmat(u), rt.expmap_to_rotmat(v), atol=1e-6)
    # per joint, time on axis 1 of (J, T, 3)
    both = np.stack([v, v * 0.0])
    np.testing.assert_allclose(rt.unwrap_expmap(both, axis=1)[0], u, atol=1e-12)


# ---------------------------------------------------------------- MotionFormat
def make_motion(t=20, j=24):
    e = RNG.normal(size=(t, j, 3)) * 0.4
    p = np.cumsum(RNG.normal(size=(t, 3)) * 0.01, 0) + [0, 0.95, 0]
    return e, p


def test_motion_format_layout_and_round_trip():
    sk = synthetic_skeleton()
    fmt = rep.MotionFormat(sk, "synthdyad")
    assert fmt.dim == sk.num_joints * 3 + 6 == 78
    e, p = make_motion()
    x = fmt.encode(e, p)
    assert x.shape == (20, 78)
    np.testing.assert_array_equal(x[:, 0:3], e[:, 0])  # root exp-map first
    np.testing.assert_array_equal(x[:, 3:6], e[:, 1])
    np.testing.assert_array_equal(x[:, 72:75], p)
    np.testing.assert_allclose(x[1:, 75:78], np.diff(p, axis=0) * 30)
    np.testing.assert_array_equal(x[0, 75:78], x[1, 75:78])
    e2, p2 = fmt.decode(x)
    np.testing.assert_array_equal(e2, e)
    np.testing.assert_array_equal(p2, p)
    _, p3 = fmt.decode(x, integrate_velocity=True)
    np.testing.assert_allclose(p3, p, atol=1e-12)
    assert len(fmt.channel_names()) == fmt.dim


def test_motion_format_constant_velocity_and_single_frame():
    fmt = rep.MotionFormat(synthetic_skeleton())
    e = np.zeros((10, 24, 3))
    p = np.stack([np.arange(10) / 30.0 * 1.5, np.full(10, 0.9), np.zeros(10)], -1)  # 1.5 m/s along x
    x = fmt.encode(e, p)
    np.testing.assert_allclose(x[:, fmt.root_vel_slice], np.tile([1.5, 0, 0], (10, 1)), atol=1e-12)
    one = fmt.encode(e[:1], p[:1])
    np.testing.assert_array_equal(one[:, fmt.root_vel_slice], 0.0)


def test_motion_format_torch_batched_matches_numpy():
    fmt = rep.MotionFormat(synthetic_skeleton())
    e, p = make_motion()
    x = fmt.encode(e, p)
    xt = fmt.encode(torch.tensor(np.stack([e, e])), torch.tensor(np.stack([p, p])))
    assert xt.shape == (2, 20, 78)
    np.testing.assert_allclose(xt[1].numpy(), x, atol=1e-12)
    et, pt = fmt.decode(xt)
    np.testing.assert_allclose(et[0].numpy(), e, atol=1e-12)
    pos = fmt.positions(xt)
    assert pos.shape == (2, 20, 24, 3)
    np.testing.assert_allclose(pos[0].numpy(), fmt.positions(x), atol=1e-10)


def test_motion_format_validation_names_file_and_problem(tmp_path):
    fmt = rep.MotionFormat(synthetic_skeleton(), "synthdyad")
    e, p = make_motion()
    x = fmt.encode(e, p)
    x[3, 10] = np.nan
    with pytest.raises(MotionError, match=r"clip\.npz.*NaN/Inf.*frame 3, dim 10"):
        fmt.validate(x, path="clip.npz")
    x[3, 10] = 0.0
    x[5, 2] = np.inf
    with pytest.raises(MotionError, match="non-finite"):
        fmt.validate(torch.tensor(x))
    with pytest.raises(MotionError, match=r"\(\.\.\., T, 78\)"):
        fmt.validate(np.zeros((5, 77)), path="bad.npz")
    with pytest.raises(MotionError):
        fmt.encode(np.zeros((5, 23, 3)), np.zeros((5, 3)))
    with pytest.raises(MotionError):
        fmt.encode(np.zeros((5, 24, 3)), np.zeros((4, 3)))
    assert fmt.validate(np.zeros((2, 7, 78))).shape == (2, 7, 78)


def test_motion_format_dict_round_trip_through_json():
    fmt = rep.MotionFormat(seg51_skeleton(), "seg")
    d = json.loads(json.dumps(fmt.to_dict()))
    back = rep.MotionFormat.from_dict(d)
    assert back == fmt and back.dim == 51 * 3 + 6
    np.testing.assert_allclose(back.skeleton.offsets, fmt.skeleton.offsets, atol=1e-9)
    d["dim"] = 12
    with pytest.raises(MotionError, match="dim"):
        rep.MotionFormat.from_dict(d, path="manifest.json")
    with pytest.raises(MotionError, match="manifest.json"):
        rep.MotionFormat.from_dict({"kind": "human_expmap", "parents": [-1]}, path="manifest.json")


# ---------------------------------------------------------------- NormStats
def test_norm_stats_normalise_denormalise_and_floor(tmp_path):
    x = RNG.normal(loc=3.0, scale=2.0, size=(500, 6))
    x[:, 5] = 7.0  # constant dimension
    st = rep.NormStats.from_data(x)
    z = st.normalize(x)
    np.testing.assert_allclose(z[:, :5].mean(0), 0.0, atol=1e-10)
    np.testing.assert_allclose(z[:, :5].std(0), 1.0, atol=1e-10)
    assert st.std[5] == pytest.approx(1e-3)
    np.testing.assert_allclose(z[:, 5], 0.0)
    np.testing.assert_allclose(st.denormalize(z), x, atol=1e-10)
    zt = st.normalize(torch.tensor(x, dtype=torch.float32))
    assert zt.dtype == torch.float32
    np.testing.assert_allclose(zt.numpy(), z, atol=1e-4)
    path = tmp_path / "stats.npz"
    st.save(path, prefix="motion_")
    back = rep.NormStats.load(path, prefix="motion_")
    np.testing.assert_array_equal(back.mean, st.mean)
    np.testing.assert_array_equal(back.std, st.std)
    d = rep.NormStats.from_dict(json.loads(json.dumps(st.to_dict())))
    np.testing.assert_array_equal(d.std, st.std)
    with pytest.raises(MotionError):
        st.normalize(np.zeros((3, 5)))


def test_norm_stats_bad_files_raise_data_error(tmp_path):
    with pytest.raises(DataError, match="missing.npz.*does not exist"):
        rep.NormStats.load(tmp_path / "missing.npz")
    np.savez(tmp_path / "other.npz", foo=np.zeros(3))
    with pytest.raises(DataError, match="other.npz.*lacks"):
        rep.NormStats.load(tmp_path / "other.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(DataError, match="junk.npz"):
        rep.NormStats.load(tmp_path / "junk.npz")
    np.savez(tmp_path / "nan.npz", mean=np.array([np.nan]), std=np.ones(1))
    with pytest.raises(DataError, match="nan.npz.*NaN"):
        rep.NormStats.load(tmp_path / "nan.npz")


def test_quat_continuity_removes_sign_flips():
    angles = np.linspace(0.0, 3.0 * np.pi, 50)
    q = rt.expmap_to_quat(rt.rotmat_to_expmap(rt.expmap_to_rotmat(angles[:, None] * [0.0, 1.0, 0.0])))
    assert ((q[1:] * q[:-1]).sum(-1) < 0).any()
    c = rt.quat_continuity(q)
    assert ((c[1:] * c[:-1]).sum(-1) > 0).all()
    np.testing.assert_allclose(rt.quat_to_rotmat(c), rt.quat_to_rotmat(q), atol=1e-12)
