"""Clips from the authors' layouts (:mod:`proact.data.official.layout`) in the G1 format."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from proact.audio.layout import FEATURE_DIM
from proact.audio.offline import extract_features
from proact.core.constants import FPS
from proact.data.clips import Clip
from proact.data.official.g1_bvh import read_official_bvh
from proact.data.official.layout import AudioMotionItem, load_mono, read_state
from proact.errors import AudioError
from proact.motion.g1_format import G1MotionFormat

G1_FORMAT = G1MotionFormat()


def audio_motion_clips(
    item: AudioMotionItem,
    split: str,
    clip_len: int = 150,
    features: Callable[..., np.ndarray] | None = None,
    fmt: G1MotionFormat = G1_FORMAT,
) -> list[Clip]:
    """One recording -> non-overlapping ``clip_len`` clips (tail dropped, counted in the meta).

    motion (clip_len, J + 6) in ``fmt`` (the G1-23's 29 by default, 35 for the 29-DoF G1), audio_agent from the left file, audio_user from the right one,
    both 181-d at 30 fps; ``meta.state`` holds the per-frame state (stand 0, sit 1, walk 2).
    """
    feats = features or extract_features
    motion = read_official_bvh(item.motion, fps=FPS)
    src = read_official_bvh(item.motion, fps=None)
    state = read_state(item.state, src.num_frames)
    # state is per source frame: the nearest source frame of each 30 fps frame
    src_idx = np.minimum(np.round(np.arange(motion.num_frames) * src.fps / FPS).astype(int), len(state) - 1)
    state = state[src_idx]
    (left, sr_l), (right, sr_r) = load_mono(item.audio_left), load_mono(item.audio_right)
    if sr_l != sr_r or len(left) != len(right):
        raise AudioError(
            item.audio_right,
            f"{len(right)} samples at {sr_r} Hz, but the left file has {len(left)} at {sr_l} Hz",
        )
    dur_audio, dur_motion = len(left) / sr_l, src.num_frames / src.fps
    if abs(dur_audio - dur_motion) > 1.0 / src.fps:
        raise AudioError(
            item.audio_left,
            f"{dur_audio:.3f} s of audio for {dur_motion:.3f} s of motion in {item.motion.name}",
        )
    agent, user = feats(left, sr_l), feats(right, sr_r)
    t = min(motion.num_frames, len(agent), len(user))
    x = motion.vectors(fmt)
    n = t // clip_len
    clips = []
    for k in range(n):
        a, b = k * clip_len, (k + 1) * clip_len
        clips.append(
            Clip(
                clip_id=f"{item.name}_{k:03d}",
                split=split,
                motion=x[a:b],
                audio_agent=agent[a:b],
                audio_user=user[a:b],
                meta={
                    "recording": item.name,
                    "start_frame": a,
                    "state": state[a:b].tolist(),
                    "source_fps": src.fps,
                    "sample_rate": sr_l,
                },
            )
        )
    if clips and t - n * clip_len:
        clips[-1].meta["dropped_tail_frames"] = int(t - n * clip_len)
    return clips


def text_motion_clips(
    path: Path,
    captions: dict[str, str],
    split: str,
    rng: np.random.Generator,
    clip_len: int = 150,
    fmt: G1MotionFormat = G1_FORMAT,
) -> tuple[list[Clip], int]:
    """One SeG file in the G1 format -> clips with N(0, 1) audio features (the ControlNet's
    training audio) and captions [intent, pose, motion]; short files are padded by holding the
    last pose, long ones give consecutive windows plus one aligned to the end.

    Returns the clips and the padded frame count.
    """
    m = read_official_bvh(path, fps=FPS)
    x = m.vectors(fmt)
    pad = 0
    if len(x) < clip_len:
        pad = clip_len - len(x)
        x = np.concatenate([x, np.repeat(x[-1:], pad, axis=0)])
        x[len(x) - pad :, -3:] = 0.0  # a held pose has zero root velocity
        starts = [0]
    else:
        starts = list(range(0, len(x) - clip_len + 1, clip_len))
        if starts[-1] + clip_len < len(x):
            starts.append(len(x) - clip_len)
    caps = [captions["intent"], captions["pose"], captions["motion"]]
    out = []
    for w, s in enumerate(starts):
        out.append(
            Clip(
                clip_id=f"{path.stem}_{w:02d}",
                split=split,
                motion=x[s : s + clip_len],
                audio_agent=rng.standard_normal((clip_len, FEATURE_DIM)).astype(np.float32),
                audio_user=rng.standard_normal((clip_len, FEATURE_DIM)).astype(np.float32),
                label=captions["label"],
                captions=caps,
                meta={"file": path.name, "start_frame": s, "padded_frames": pad, "source_fps": m.source_fps},
            )
        )
    return out, pad


__all__ = ["G1_FORMAT", "audio_motion_clips", "text_motion_clips"]
