"""The release's 181-d streaming features (features=official, issue 28) against fixtures made by
running their extractor on a synthesised WAV (tests/data/official_model/README.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("librosa")

from proact.audio.official import DIM, FEATURES, OfficialStreamingFeatures  # noqa: E402
from proact.core.export import check_features  # noqa: E402
from proact.errors import AudioError, CheckpointError  # noqa: E402

DATA = Path(__file__).parents[1] / "data" / "official_model" / "release_features.npz"


def synth(sr: int = 16000, seconds: float = 7.0, seed: int = 7) -> np.ndarray:
    """The fixture script's signal: a gliding voiced tone in syllable bursts, phrase pauses, noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(sr * seconds)) / sr
    f0 = 140 + 30 * np.sin(2 * np.pi * 0.3 * t)
    voiced = sum(np.sin(2 * np.pi * k * np.cumsum(f0) / sr) / k for k in range(1, 6))
    env = np.clip(np.sin(2 * np.pi * 4.0 * t), 0, None) ** 2 * (t % 2.5 < 2.0)
    noise = rng.standard_normal(t.size) * (np.sin(2 * np.pi * 1.3 * t) > 0.8)
    return (0.25 * env * voiced + 0.03 * noise).astype(np.float32)


def _windows_as_the_server_reads_them(tmp_path: Path, sr: int = 16000, window_s: float = 2.0):
    """Each window written as the server writes it (a PCM_16 WAV) and read back."""
    import soundfile

    y, n = synth(sr), int(sr * window_s)
    for i, a in enumerate(range(0, y.size, n)):
        path = tmp_path / f"w{i}.wav"
        soundfile.write(path, y[a : a + n], sr)
        data, file_sr = soundfile.read(path, dtype="float32")
        yield data, file_sr


def test_streaming_features_equal_the_release_on_a_synthesised_wav(tmp_path):
    with np.load(DATA) as z:
        ref = {k: z[k] for k in z.files}
    threadpoolctl = pytest.importorskip("threadpoolctl")
    ext = OfficialStreamingFeatures()
    # one BLAS thread, as the fixture was made: librosa's filterbank products are BLAS calls
    # whose rounding depends on the thread count (64 ulp at 2 threads, 6e-5 on an MFCC of ~8)
    with threadpoolctl.threadpool_limits(1):
        got = [ext.push_window(w, sr) for w, sr in _windows_as_the_server_reads_them(tmp_path)]
    assert len(got) == 4
    for i, (new, overlap) in enumerate(got):
        assert new.shape == ref[f"new_{i}"].shape and new.shape[1] == DIM
        np.testing.assert_allclose(new, ref[f"new_{i}"], atol=1e-5, rtol=0)
        if i == 0:
            assert overlap is None
        else:
            np.testing.assert_allclose(overlap, ref[f"overlap_{i}"], atol=1e-5, rtol=0)
    # the overlap is the previous window's tail recomputed with more context: it differs
    assert not np.allclose(ref["overlap_2"], ref["new_1"][-30:], atol=1e-3)
    assert float(np.abs(ref["new_1"][:, 40:52]).max()) > 0.1  # chroma present, not a silent fixture


def test_layout_is_recorded_and_refused_against_proact_features(tmp_path):
    from proact.audio.streaming import StreamingFeatureExtractor

    assert OfficialStreamingFeatures().features == FEATURES
    proact_runtime = StreamingFeatureExtractor(16000, tempogram="centered").features
    with pytest.raises(CheckpointError, match="layout"):
        check_features(FEATURES, proact_runtime)
    with pytest.raises(CheckpointError, match="layout"):
        check_features(proact_runtime, FEATURES)
    with pytest.raises(AudioError, match="NaN"):
        OfficialStreamingFeatures().push_window(np.array([0.0, np.nan], dtype=np.float32), 16000)


def test_speed_suite_times_the_release_path():
    from proact.eval.speed_features import _official, speech_like

    # 3 s in 2 s windows: the buffer's centred frames are 1 + 46080 / 512 = 91, the last held back
    n = _official(speech_like(3.0, 16000), 16000, 2.0)
    assert n == 90


# 3 frames is the release's shortest buffer (2 hops of samples). On a row shorter than half the
# median window (15 frames) librosa's own hpss is not equal to itself: scipy's median filter
# reads past the row, so two calls on the same input differ (seen on 1-2 frames, and once in a
# CI run on 3). There the kernel is not used (hpss delegates to librosa), which is what is
# checked; from 20 frames on the result must be bit-identical.
@pytest.mark.parametrize("frames", [3, 20, 31, 32, 91])
def test_running_median_hpss_equals_librosas(frames):
    import librosa

    from proact.audio.official_hpss import KERNEL, hpss, median_along

    y = synth(15360, seconds=max(frames - 1, 0) * 512 / 15360 + 1e-3)[: max(1, (frames - 1) * 512)]
    with np.errstate(all="ignore"):
        D = librosa.stft(y + 1e-3 * np.cos(np.arange(y.size, dtype=np.float32)), n_fft=2048)
        ref, got = librosa.decompose.hpss(D), hpss(D)
    for a, b in zip(ref, got, strict=True):
        assert a.shape == b.shape
        if frames > KERNEL // 2:
            np.testing.assert_array_equal(a, b)
    if frames < KERNEL:
        assert median_along(np.abs(D), 1) is None  # librosa's own hpss, not the kernel
