"""Metrics on constructed inputs with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from proact.errors import MotionError
from proact.eval import metrics as M


def test_frechet_identical_sets_is_zero() -> None:
    x = np.random.default_rng(0).normal(size=(500, 8))
    assert M.frechet_distance_features(x, x) == pytest.approx(0.0, abs=1e-8)


def test_frechet_matches_closed_form_for_gaussians() -> None:
    rng = np.random.default_rng(1)
    f = 5
    a = rng.normal(size=(f, f))
    s1 = a @ a.T + 0.1 * np.eye(f)
    b = rng.normal(size=(f, f))
    s2 = b @ b.T + 0.1 * np.eye(f)
    mu1, mu2 = rng.normal(size=f), rng.normal(size=f)
    # closed form via the PSD square root of s1: tr((s1^1/2 s2 s1^1/2)^1/2)
    w, v = np.linalg.eigh(s1)
    r = v @ np.diag(np.sqrt(w)) @ v.T
    ww = np.linalg.eigvalsh(r @ s2 @ r)
    expect = np.sum((mu1 - mu2) ** 2) + np.trace(s1) + np.trace(s2) - 2 * np.sqrt(ww).sum()
    assert M.frechet_distance(mu1, s1, mu2, s2) == pytest.approx(expect, rel=1e-9)
    # diagonal covariances have the elementwise formula
    d1, d2 = np.diag([1.0, 4.0]), np.diag([9.0, 1.0])
    got = M.frechet_distance(np.zeros(2), d1, np.ones(2), d2)
    assert got == pytest.approx(2 + (1 - 3) ** 2 + (2 - 1) ** 2)


def test_frechet_stable_for_rank_deficient_covariance() -> None:
    rng = np.random.default_rng(2)
    # 10 samples in 32 dims: both covariances have rank <= 9
    a, b = rng.normal(size=(10, 32)), rng.normal(size=(10, 32)) + 0.5
    d = M.frechet_distance_features(a, b)
    assert np.isfinite(d) and d > 0
    assert M.frechet_distance_features(a, a) == pytest.approx(0.0, abs=1e-7)


def _beats_motion(beat_times: np.ndarray, seconds: float = 10.0, fps: int = 30) -> np.ndarray:
    """A wrist that stops (speed minimum) exactly at each beat time."""
    t = np.arange(int(seconds * fps)) / fps
    x = np.zeros_like(t)
    # position = integral of a speed profile that dips to zero at every beat
    speed = np.ones_like(t)
    for b in beat_times:
        speed *= 1 - np.exp(-((t - b) ** 2) / (2 * 0.05**2))
    x = np.cumsum(speed) / fps
    pos = np.zeros((len(t), 2, 3))
    pos[:, 1, 0] = x
    return pos


def test_beat_align_on_and_off_the_onsets() -> None:
    onsets = np.arange(0.7, 9.5, 0.8)
    pos = _beats_motion(onsets)
    beats = M.motion_beats(pos, joints=[1])
    on = M.beat_align(beats, onsets)
    # the same motion 1 s late: 0.2 s off the 0.8 s onset grid
    late = M.beat_align(beats + 1.0, onsets)
    assert on > 0.9
    assert late < 0.25


def test_beat_align_sides_and_empty() -> None:
    assert np.isnan(M.beat_align(np.array([]), np.array([1.0])))
    assert M.beat_align(np.array([1.0]), np.array([])) == 0.0
    assert M.beat_align(np.array([1.0, 5.0]), np.array([1.0]), side="audio") == pytest.approx(1.0)
    assert M.beat_align(np.array([1.0, 5.0]), np.array([1.0]), side="motion") == pytest.approx(0.5)


def test_div_k_constant_is_zero_and_scales() -> None:
    const = np.ones((3, 100, 7))
    assert M.div_k_temporal(const) == 0.0
    x = np.random.default_rng(3).normal(size=(4, 600, 5))
    assert M.div_k_temporal(2 * x) == pytest.approx(4 * M.div_k_temporal(x))


def test_div_kinetic_identical_sequences_zero_distinct_positive() -> None:
    rng = np.random.default_rng(4)
    seqs = [np.cumsum(rng.normal(size=(60, 4, 3)), axis=0) * 0.01 for _ in range(5)]
    assert M.div_kinetic([seqs[0]] * 3, reference=seqs) == pytest.approx(0.0, abs=1e-9)
    assert M.div_kinetic(seqs) > 0


def test_bad_shapes_raise_typed_errors() -> None:
    with pytest.raises(MotionError):
        M.joint_speed(np.zeros((10, 3)))
    with pytest.raises(MotionError):
        M.gaussian_stats(np.array([[np.nan, 1.0], [0.0, 1.0]]))


def test_speed_correlation_same_shifted_and_still() -> None:
    from proact.eval.metrics import speed_correlation

    t = np.arange(150) / 30.0
    rng = np.random.default_rng(0)

    def clip(phase: float) -> np.ndarray:
        p = np.zeros((150, 3, 3))
        p[:, :, 0] = np.sin(2 * np.pi * 0.7 * t + phase)[:, None] * np.array([1.0, 0.5, 0.2])
        p[:, :, 1] = 0.3 * np.sin(2 * np.pi * 1.9 * t + 2 * phase)[:, None]
        return p

    a = clip(0.0)
    assert speed_correlation(a, a) == pytest.approx(1.0)
    noisy = a + 0.002 * rng.standard_normal(a.shape)
    assert speed_correlation(noisy, a) > 0.5
    assert speed_correlation(clip(1.3), a) < speed_correlation(noisy, a) - 0.3
    assert np.isnan(speed_correlation(np.ones((150, 3, 3)), a))  # a still body has no envelope


def test_motion_energy_on_known_trajectories() -> None:
    t = np.arange(31)[:, None, None] / 30.0  # 1 s at 30 fps
    line = np.broadcast_to(np.concatenate([2.0 * t, 0 * t, 0 * t], -1), (31, 2, 3))[None]  # 2 m/s
    speed, accel = M.motion_energy(line, fps=30)
    assert speed == pytest.approx(2.0) and accel == pytest.approx(0.0, abs=1e-9)
    para = np.concatenate([0.5 * 4.0 * t**2, 0 * t, 0 * t], -1)[None]  # x = a t^2 / 2, a = 4 m/s^2
    assert M.motion_energy(para, fps=30)[1] == pytest.approx(4.0)
    # twice the amplitude: twice the speed and the acceleration
    s2, a2 = M.motion_energy(2 * para, fps=30)
    assert (s2, a2) == pytest.approx(tuple(2 * v for v in M.motion_energy(para, fps=30)))
    with pytest.raises(MotionError, match="T >= 3"):
        M.motion_energy(np.zeros((1, 2, 4, 3)))
    with pytest.raises(MotionError, match="NaN"):
        M.motion_energy(np.full((1, 5, 4, 3), np.nan))
