"""The named Table 2 metric variants against my own loop-for-loop ports of the published code.

The ports below are written for these tests from the public reference files (read, not
copied; the project holds its vectorised implementations in ``proact.eval.motion.beats`` and
``proact.eval.metrics``):

- FACT/AIST++ BeatAlign: ``google-research/mint`` ``tools/calculate_beat_scores.py`` at commit
  46661bc24be4c038906610e7c89becacea7e2d43 (``motion_peak_onehot``, ``alignment_score``,
  sigma 3 and order 10 at 60 fps; music beats = librosa ``beat_track`` of its audio features).
- Bailando BeatAlign: ``lisiyao21/Bailando`` ``utils/beat_align_score.py`` at commit
  9b0b127fae60afaaa1a2977a6aa07113e2b30cfe (``calc_db``, ``BA``: gaussian_filter 5, sigma 3).
- Bailando Div_kin: ``utils/features/utils.py`` at 0f4deb23d7501f0abe5deccf1b2f84e768db6e08
  (``calc_average_velocity_*``, ``calc_average_acceleration``), ``utils/features/kinetic.py``
  (``KineticFeatures``: sliding window 2, up "y") and ``utils/metrics_new.py`` at
  f281cfd4e9cacfbfe45dc8c7957469279306f6c6 (``normalize`` with std + 1e-10,
  ``calculate_avg_distance``).
- EMAGE/BEAT BC: ``PantoMatrix/PantoMatrix`` ``emage_evaltools/mertic.py`` at
  0bbb03dfb969e8182cc4fe22facafda75f892dcc (``BC.load_motion``, ``BC.GAHR``, ``BC.compute``).
- T2M R-precision: ``Dai-Wenxun/MotionLCM`` ``mld/models/metrics/tm2t.py`` at
  407a531d1611457c7591f06a74301c4727c1f8af (``TM2TMetrics.compute``, ``calculate_top_k``).

Constants given per frame at 60 fps are converted to the source rate (30 fps here), as the
project's variants do.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from proact.errors import AudioError, ConfigError, DataError, MotionError
from proact.eval import metrics as M
from proact.eval.motion import beats as B

FPS = 30.0
UPPER = list(range(1, 16))


# ----------------------------------------------------------------------------- reference ports


def ref_fact(joints: np.ndarray, music_beat_idxs: np.ndarray, fps: float = FPS) -> float:
    from scipy.signal import argrelextrema

    velocity = np.zeros_like(joints, dtype=np.float32)
    velocity[1:] = joints[1:] - joints[:-1]
    envelope = np.sum(np.linalg.norm(velocity, axis=2), axis=1)
    peak_idxs = argrelextrema(envelope, np.less, axis=0, order=int(round(10 * fps / 60)))[0]
    sigma = 3 * fps / 60
    music = np.asarray([b for b in music_beat_idxs if b < len(joints)])
    if len(peak_idxs) == 0 or len(music) == 0:
        return 0.0
    score_all = []
    for idx in peak_idxs:
        dists = np.abs(music - idx).astype(np.float32)
        score_all.append(np.exp(-(dists[np.argmin(dists)] ** 2) / 2 / sigma**2))
    return float(sum(score_all) / len(score_all))


def ref_bailando(keypoints: np.ndarray, music_beat_idxs: np.ndarray, fps: float = FPS) -> float:
    from scipy.ndimage import gaussian_filter
    from scipy.signal import argrelextrema

    kinetic_vel = np.mean(np.sqrt(np.sum((keypoints[1:] - keypoints[:-1]) ** 2, axis=2)), axis=1)
    kinetic_vel = gaussian_filter(kinetic_vel, 5 * fps / 60)
    motion_beats = argrelextrema(kinetic_vel, np.less)
    music = [b for b in music_beat_idxs if b < len(kinetic_vel)]
    sig2 = (3 * fps / 60) ** 2
    if len(motion_beats[0]) == 0 or not music:
        return 0.0
    ba = 0.0
    for bb in music:
        ba += np.exp(-np.min((motion_beats[0] - bb) ** 2) / 2 / sig2)
    return float(ba / len(music))


def ref_emage_bc(
    pose: np.ndarray, onsets: np.ndarray, mmae: np.ndarray, upper: list[int], fps: float = FPS
) -> float:
    from scipy.signal import argrelextrema

    data = pose.reshape(len(pose), -1)
    joints = data.transpose(1, 0)
    dt = 1 / fps
    init_vel = (joints[:, 1:2] - joints[:, :1]) / dt
    middle_vel = (joints[:, 2:] - joints[:, 0:-2]) / (2 * dt)
    final_vel = (joints[:, -1:] - joints[:, -2:-1]) / dt
    vel = np.concatenate([init_vel, middle_vel, final_vel], 1).transpose(1, 0).reshape(data.shape[0], -1, 3)
    vel = np.linalg.norm(vel, axis=2) / mmae
    beat_vel_all = []
    for i in range(vel.shape[1]):
        vel_mask = np.where(vel[:, i] > 0.1)
        beat_vel = argrelextrema(vel[:, i], np.less, order=int(round(7 * fps / 30)))
        beat_vel_all.append(np.array([j for j in beat_vel[0] if j in vel_mask[0]]))
    onsets = [o for o in onsets if o < len(pose) / fps]
    scores = []
    for its, b in enumerate(beat_vel_all):
        if its not in upper:
            continue
        if b.size == 0 or not onsets:
            scores.append(0)
            continue
        pose_bt = b / fps
        total = 0.0
        for o in onsets:
            l2_min = min(abs(a - o) for a in pose_bt)
            total += math.exp(-(l2_min**2) / (2 * 0.3**2))
        scores.append(total / len(onsets))
    return sum(scores) / len(upper)


def ref_kinetic(positions: np.ndarray, frame_time: float) -> np.ndarray:
    t = len(positions)

    def avg_vel(i: int, j: int) -> np.ndarray:
        n, v = 0, np.zeros(3)
        for w in range(-2, 3):
            if i + w - 1 < 0 or i + w >= t:
                continue
            v += positions[i + w][j] - positions[i + w - 1][j]
            n += 1
        return v / (n * frame_time)

    def avg_acc(i: int, j: int) -> float:
        n, a = 0, np.zeros(3)
        for w in range(-2, 3):
            if i + w - 1 < 0 or i + w + 1 >= t:
                continue
            v2 = (positions[i + w + 1][j] - positions[i + w][j]) / frame_time
            v1 = (positions[i + w][j] - positions[i + w - 1][j]) / frame_time
            a += (v2 - v1) / frame_time
            n += 1
        return float(np.linalg.norm(a / n))

    out = []
    for j in range(positions.shape[1]):
        h = sum(np.linalg.norm(avg_vel(i, j)[[0, 2]]) ** 2 for i in range(1, t)) / (t - 1.0)
        v = sum(np.linalg.norm(avg_vel(i, j)[[1]]) ** 2 for i in range(1, t)) / (t - 1.0)
        e = sum(avg_acc(i, j) for i in range(1, t)) / (t - 1.0)
        out.append((h, v, e))
    return np.asarray(out)  # (J, 3): per joint [h, v, e] as Bailando orders them


def ref_div_bailando(pred: list[np.ndarray], gt: list[np.ndarray], fps: float = FPS) -> float:
    fp = np.stack([ref_kinetic(p, 1 / fps).ravel() for p in pred])
    fg = np.stack([ref_kinetic(g, 1 / fps).ravel() for g in gt])
    mean, std = fg.mean(axis=0), fg.std(axis=0)
    fp = (fp - mean) / (std + 1e-10)
    n, dist = len(fp), 0.0
    for i in range(n):
        for j in range(i + 1, n):
            dist += np.linalg.norm(fp[i] - fp[j])
    return dist / ((n * n - n) / 2)


def ref_t2m(motion: np.ndarray, text: np.ndarray, perm: np.ndarray, r_size: int = 32) -> dict[str, float]:
    texts, motions = text[perm], motion[perm]
    top = np.zeros(3)
    match = 0.0
    for i in range(len(perm) // r_size):
        gt_ = texts[i * r_size : (i + 1) * r_size]
        gm = motions[i * r_size : (i + 1) * r_size]
        d = np.sqrt(np.maximum(-2 * gt_ @ gm.T + (gt_**2).sum(1, keepdims=True) + (gm**2).sum(1), 0))
        match += np.trace(d)
        arg = np.argsort(d, axis=1, kind="stable")
        correct = np.zeros(r_size, dtype=bool)
        for k in range(3):
            correct |= arg[:, k] == np.arange(r_size)
            top[k] += correct.sum()
    count = len(perm) // r_size * r_size
    return {"top1": top[0] / count, "top2": top[1] / count, "top3": top[2] / count, "mm_dist": match / count}


# ----------------------------------------------------------------------------- fixtures


def planted_motion(
    beats: list[int], t: int = 150, n_joints: int = 24, drift: float = 0.5, seed: int = 0
) -> np.ndarray:
    """Every joint moves back and forth along x, stopping at the ``beats`` frames; an
    asymmetric stroke (slower start than end) makes each stop a strict speed minimum under
    backward and central differences; a constant z drift keeps the stop's speed above EMAGE's
    0.1 x mean threshold."""
    inc = np.zeros(t)
    edges = [0, *beats, t]
    for k in range(len(edges) - 1):
        a, b = edges[k], edges[k + 1]
        u = (np.arange(a + 1, b) - a) / (b - a) if b > a + 1 else np.zeros(0)
        inc[a + 1 : b] = (-1) ** k * np.sin(np.pi * u) * (1.0 + 0.8 * u) * 0.02
    x = np.cumsum(inc)
    rest = np.random.default_rng(seed).normal(size=(n_joints, 3)) * 0.3
    pos = np.repeat(rest[None], t, axis=0)
    pos[..., 0] += x[:, None]
    pos[..., 2] += drift * np.arange(t)[:, None] / t
    return pos


def onset_env(frames: list[int], t: int = 150) -> np.ndarray:
    env = np.full(t, 0.05)
    env[frames] = 5.0
    return env


def librosa_tracked(env: np.ndarray) -> np.ndarray:
    import librosa

    _, b = librosa.beat.beat_track(
        onset_envelope=np.asarray(env, np.float32), sr=15360, hop_length=512, tightness=100
    )
    return np.asarray(b)


def librosa_onsets(env: np.ndarray) -> np.ndarray:
    import librosa

    return librosa.onset.onset_detect(
        onset_envelope=np.asarray(env, np.float32), sr=15360, hop_length=512, units="time"
    )


BEATS = [20, 38, 61, 80, 99, 121]


# ----------------------------------------------------------------------------- agreement


def test_scores_equal_their_ports_on_the_same_beats() -> None:
    """Score level: the same beat lists through the project's function and the ports' loops."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        mb = np.sort(rng.choice(150, 8, replace=False))
        ab = np.sort(rng.choice(150, 6, replace=False))
        sig = 3 * FPS / 60
        fact_loop = np.mean([np.exp(-(np.min(np.abs(ab - m)) ** 2) / 2 / sig**2) for m in mb])
        assert B.gaussian_hits(mb, ab, sig) == pytest.approx(fact_loop, abs=1e-6)
        bail_loop = sum(np.exp(-np.min((mb - b) ** 2) / 2 / sig**2) for b in ab) / len(ab)
        assert B.gaussian_hits(ab, mb, sig) == pytest.approx(bail_loop, abs=1e-6)
        on, pb = ab / FPS, mb / FPS
        gahr = sum(math.exp(-(min(abs(a - o) for a in pb) ** 2) / (2 * 0.09)) for o in on) / len(on)
        assert B.gaussian_hits(on, pb, 0.3) == pytest.approx(gahr, abs=1e-6)


@pytest.mark.parametrize("kind", ["planted", "random", "frozen"])
def test_variants_equal_their_ports_end_to_end(kind: str) -> None:
    """From joint positions and the onset envelope (librosa beats on both sides) to the score."""
    rng = np.random.default_rng(7)
    if kind == "planted":
        pos = planted_motion(BEATS)
    elif kind == "random":
        pos = np.cumsum(rng.normal(scale=0.01, size=(150, 24, 3)), axis=0)
    else:
        pos = np.repeat(rng.normal(size=(1, 24, 3)), 150, axis=0)
    env = onset_env([b + 1 for b in BEATS]) if kind != "random" else np.abs(rng.normal(size=150))
    train = [planted_motion(BEATS, seed=s) + rng.normal(scale=1e-3, size=(150, 24, 3)) for s in range(3)]
    mmae = B.training_mean_speed(train, FPS)
    scorer = B.BeatScorer(UPPER, mmae)
    bc = B.BeatClip("c0", pos, env, FPS)
    tracked, onsets = librosa_tracked(env), librosa_onsets(env)
    want = {
        "fact": ref_fact(pos, tracked),
        "bailando": ref_bailando(pos, tracked),
        "emage_bc": ref_emage_bc(pos, onsets, mmae, UPPER),
    }
    for v, ref in want.items():
        got = scorer.score(bc, v).score
        assert got == pytest.approx(ref, rel=0.01, abs=1e-6), (v, got, ref)
        if kind == "frozen":
            assert got == 0.0 and scorer.score(bc, v).n_motion_beats == 0
    for v in B.VARIANTS:  # the functional API is the scorer's
        assert (
            B.beat_align_variant(pos, env, v, joints=UPPER, mean_speed=mmae).score
            == scorer.score(bc, v).score
        )
    if kind == "frozen":
        assert scorer.score(bc, "proact").score == 0.0
    if kind == "planted":  # the stops are found where they were planted
        assert list(B.fact_motion_beats(pos, FPS)) == BEATS
        per_joint = B.emage_joint_beats(pos, FPS, mmae, UPPER)
        assert all(list(b) == BEATS for b in per_joint)


def test_click_track_known_answers() -> None:
    """Motion beats on the clicks: 1; 0.1 s late: exp(-0.1^2 / (2 sigma^2)) for each sigma."""
    clicks = np.asarray(BEATS) / FPS
    for sigma in (3 * FPS / 60 / FPS, 0.3, 0.1):  # fact/bailando 0.05 s, emage_bc 0.3 s, proact 0.1 s
        assert B.gaussian_hits(clicks, clicks, sigma) == pytest.approx(1.0)
        assert B.gaussian_hits(clicks + 0.1, clicks, sigma) == pytest.approx(math.exp(-0.01 / (2 * sigma**2)))
    # end to end through the detectors: planted stops on the clicks, then 3 frames (0.1 s) late
    pos = planted_motion(BEATS)
    late = planted_motion([b + 3 for b in BEATS])
    frames = np.asarray(BEATS)
    assert B.score_fact(B.BeatClip("a", pos, onset_env(BEATS)), frames).score == pytest.approx(1.0)
    assert B.score_fact(B.BeatClip("b", late, onset_env(BEATS)), frames).score == pytest.approx(
        math.exp(-2.0)
    )
    ms = B.central_speed(pos, FPS).mean(0)
    on = frames / FPS
    assert B.score_emage_bc(B.BeatClip("a", pos, onset_env(BEATS)), on, ms, UPPER).score == pytest.approx(1.0)
    assert B.score_emage_bc(B.BeatClip("b", late, onset_env(BEATS)), on, ms, UPPER).score == pytest.approx(
        math.exp(-0.01 / (2 * 0.09))
    )
    pr = B.score_proact(B.BeatClip("a", pos, onset_env(BEATS)), on, UPPER, 0.1, "motion").score
    assert pr == pytest.approx(1.0)
    assert B.score_proact(
        B.BeatClip("b", late, onset_env(BEATS)), on, UPPER, 0.1, "motion"
    ).score == pytest.approx(math.exp(-0.5))


def test_click_track_audio_onsets_land_on_the_clicks() -> None:
    """A real click waveform through the project's feature extractor: the onset picker finds
    each click within one frame (the audio side of the end-to-end known answer)."""
    from proact.audio.offline import extract_features
    from proact.eval.motion.scorers import onset_env as env_of

    sr = 15360
    y = np.zeros(sr * 5, np.float32)
    clicks = np.asarray(BEATS) / FPS
    for c in clicks:
        i = int(c * sr)
        y[i : i + 200] = np.hanning(200) * np.sin(np.arange(200) * 0.9)
    found = B.onset_beats(env_of(extract_features(y, sr)))
    assert len(found) == len(clicks)
    assert np.abs(found - clicks).max() <= 1.0 / FPS + 1e-9


def test_div_kinetic_bailando_equals_its_port() -> None:
    rng = np.random.default_rng(1)
    gt = [np.cumsum(rng.normal(scale=0.01, size=(40, 24, 3)), axis=0) for _ in range(4)]
    gen = [np.cumsum(rng.normal(scale=0.02, size=(40, 24, 3)), axis=0) for _ in range(3)]
    ref = ref_div_bailando(gen, gt)
    assert M.div_kinetic(gen, reference=gt, variant="bailando") == pytest.approx(ref, rel=1e-6)
    f_ref = ref_kinetic(gt[0], 1 / FPS)
    f = M.kinetic_features_bailando(gt[0], FPS).reshape(3, -1).T
    np.testing.assert_allclose(f, f_ref, rtol=1e-9)
    # a still joint GT never moves: Bailando keeps its feature (std + 1e-10), proact drops it
    still = [g.copy() for g in gt]
    for s in still:
        s[:, 0] = 0.0
    jit = [s.copy() for s in still[:3]]
    for s in jit:
        s[:, 0] += rng.normal(scale=1e-4, size=(40, 3))
    assert M.div_kinetic(jit, reference=still, variant="bailando") > 1e3 * M.div_kinetic(jit, reference=still)
    with pytest.raises(ConfigError, match="Div_kin variant"):
        M.div_kinetic(gen, variant="fact")


def test_r_precision_t2m_equals_its_port_and_needs_a_full_batch() -> None:
    rng = np.random.default_rng(2)
    t = rng.normal(size=(75, 16))
    m = t + rng.normal(scale=1.0, size=t.shape)
    got = M.r_precision_t2m(m, t, seed=5)
    want = ref_t2m(m, t, np.random.default_rng(5).permutation(75))
    for k in ("top1", "top2", "top3", "mm_dist"):
        assert got[k] == pytest.approx(want[k], abs=1e-9), k
    assert got["pairs_used"] == 64 and got["pairs_dropped"] == 11
    assert 1 / 32 < got["top1"] <= got["top3"] <= 1
    with pytest.raises(ConfigError, match="not the T2M protocol"):
        M.r_precision_t2m(m[:31], t[:31])


# ----------------------------------------------------------------------------- bad input, FGD, significance


def test_bad_clips_give_typed_errors_naming_the_clip() -> None:
    pos = planted_motion(BEATS)
    env = onset_env(BEATS)
    nan = pos.copy()
    nan[7, 3, 1] = np.nan
    with pytest.raises(MotionError, match=r"clip c1: motion contains NaN or Inf \(first at frame 7\)"):
        B.check_clip(B.BeatClip("c1", nan, env), 30)
    with pytest.raises(MotionError, match="clip c2: 10 frames, shorter than the beat window"):
        B.check_clip(B.BeatClip("c2", pos[:10], env[:10]), 30)
    with pytest.raises(AudioError, match="clip c3: zero-length audio"):
        B.check_clip(B.BeatClip("c3", pos, np.zeros(0)), 30)
    with pytest.raises(DataError, match="clip c4: motion has 150 frames but its audio 100"):
        B.check_clip(B.BeatClip("c4", pos, env[:100]), 30)
    with pytest.raises(DataError, match="clip c5: motion has 90 frames but its audio 150"):
        B.check_clip(B.BeatClip("c5", pos[:90], env), 30)
    B.check_clip(B.BeatClip("ok", pos[:120], env), 30)  # streamed motion stops at the last whole chunk
    with pytest.raises(ConfigError, match="unknown BeatAlign variant"):
        B.BeatScorer(UPPER, None).score(B.BeatClip("c", pos, env), "dance")


def test_fgd_trust_warns_when_the_small_sample_bias_dominates() -> None:
    rng = np.random.default_rng(0)
    small = M.frechet_distance_features(rng.normal(size=(16, 32)), rng.normal(size=(16, 32)))
    large = M.frechet_distance_features(rng.normal(size=(400, 32)), rng.normal(size=(400, 32)))
    assert small > 10 * large  # identical distributions: the bias alone
    assert (
        M.fgd_trust(16, 16, 32)["warning"]
        and "16 windows for a 32-d latent" in M.fgd_trust(16, 16, 32)["warning"]
    )
    assert M.fgd_trust(400, 500, 32)["warning"] is None


def test_paired_bootstrap_separates_only_when_the_interval_excludes_zero() -> None:
    rng = np.random.default_rng(0)
    base = rng.uniform(size=40)
    shifted = M.paired_bootstrap(base + 0.2 + rng.normal(scale=0.05, size=40), base)
    assert shifted["separated"] and shifted["lo"] > 0 and shifted["diff"] == pytest.approx(0.2, abs=0.03)
    noise = M.paired_bootstrap(base + rng.normal(scale=0.2, size=40), base)
    assert noise["lo"] < 0 < noise["hi"] and not noise["separated"]
