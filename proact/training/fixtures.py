"""Tiny clip corpora for fast training tests and smoke runs (written in seconds).

They use the shared clip layout (:func:`proact.data.clips.write_clips`) and the synthdyad
skeleton, so every data module and the whole training pipeline run on them unchanged; the
content is simple smooth motion, not meant to be learned well.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from proact.core.constants import CONFIG_DIR
from proact.data.clips import CLIP_LEN, FEATURE_DIM, Clip, write_clips
from proact.motion.representation import MotionFormat
from proact.motion.skeleton import synthetic_skeleton
from proact.training.resolvers import register_resolvers

CAPTIONS = {
    "wave": ["wave the right hand", "give a friendly wave"],
    "point": ["point forward", "point at something ahead"],
    "nod": ["nod the head", "a small nod of agreement"],
}


def write_tiny_corpus(
    root: str | Path, kind: str = "audio", n_train: int = 12, n_val: int = 4, n_test: int = 2, seed: int = 0
) -> Path:
    """Write a corpus of short smooth clips to ``root`` (``kind`` = ``audio`` or ``text``).

    Audio-motion clips have random features; text-motion clips carry a label and captions
    (``CAPTIONS``) and noise audio, like ``synthdyad_text``.
    """
    if kind not in ("audio", "text"):
        raise ValueError(f"kind must be 'audio' or 'text', got {kind!r}")
    rng = np.random.default_rng(seed)
    fmt = MotionFormat(synthetic_skeleton(), name="synthdyad")
    J = fmt.num_joints
    t = np.arange(CLIP_LEN) / 30.0
    labels = sorted(CAPTIONS)
    clips = []
    for split, n in (("train", n_train), ("val", n_val), ("test", n_test)):
        for i in range(n):
            freq = rng.uniform(0.3, 2.0, size=(1, J, 3))
            phase = rng.uniform(0, 2 * np.pi, size=(1, J, 3))
            amp = rng.uniform(0.02, 0.3, size=(1, J, 3))
            expmap = amp * np.sin(2 * np.pi * freq * t[:, None, None] + phase)
            root_pos = np.stack([0.05 * np.sin(t), 0.9 + 0.01 * np.cos(3 * t), 0.02 * t], axis=-1)
            motion = fmt.encode(expmap, root_pos).astype(np.float32)
            label = labels[i % len(labels)] if kind == "text" else ""
            captions = list(CAPTIONS[label]) if label else []
            clips.append(
                Clip(
                    clip_id=f"{kind}-{split}-{i:03d}",
                    split=split,
                    motion=motion,
                    audio_agent=rng.standard_normal((CLIP_LEN, FEATURE_DIM)).astype(np.float32),
                    audio_user=rng.standard_normal((CLIP_LEN, FEATURE_DIM)).astype(np.float32),
                    label=label,
                    captions=captions,
                )
            )
    corpus = "synthdyad" if kind == "audio" else "synthdyad_text"
    write_clips(root, clips, corpus=corpus, motion_format=fmt.to_dict(), config={"tiny": True, "seed": seed})
    return Path(root)


def write_tiny_data_dir(
    root: str | Path, audio: tuple[int, int] = (12, 4), text: tuple[int, int] = (12, 4)
) -> Path:
    """A ``paths.data_dir`` holding tiny ``synthdyad`` (seed 0) and ``synthdyad_text`` (seed 1)
    corpora; ``audio``/``text``: (train, val) clips of each."""
    root = Path(root)
    write_tiny_corpus(root / "synthdyad", "audio", n_train=audio[0], n_val=audio[1], seed=0)
    write_tiny_corpus(root / "synthdyad_text", "text", n_train=text[0], n_val=text[1], seed=1)
    return root


def compose_train(overrides: list[str], output_dir: str | Path, config_dir: str | Path | None = None):
    """Compose ``configs/train.yaml`` outside ``@hydra.main`` (tests, notebooks).

    ``output_dir`` becomes ``paths.output_dir`` (the run folder) and the Hydra runtime
    config is registered, so ``${hydra:...}`` interpolations resolve as in a real run.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    register_resolvers()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(Path(config_dir or CONFIG_DIR).resolve()), version_base="1.3"):
        cfg = compose(config_name="train", overrides=list(overrides), return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(output_dir)
        cfg.hydra.job.num = 0
    HydraConfig.instance().set_config(cfg)
    with open_dict(cfg):
        del cfg["hydra"]
    return cfg
