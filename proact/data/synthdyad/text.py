"""The text-motion corpus ``synthdyad_text``: one semantic gesture per clip, with captions.

Label in ``label``, ``meta.gesture`` = {label, span [f0, f1) frames, side, speed, amplitude,
reps}; captions (three kinds: intent, pose, motion): train clips carry the five train
paraphrases of each kind, val/test clips the held-out one of each kind; the manifest's
``gesture_captions`` table has all of them. Audio features are N(0, 1).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from proact.core.constants import FEATURES_PER_STREAM
from proact.data.bvh.convert import vectors_to_bvh
from proact.data.bvh.write import write_bvh
from proact.data.clips import Clip, write_clips
from proact.data.synthdyad.constants import CLIP_LEN, GENERATOR_VERSION
from proact.data.synthdyad.gestures import (
    CAPTION_KINDS,
    GESTURES,
    HELD_OUT_PARAPHRASE,
    gesture_captions,
    make_gesture_clip,
)
from proact.data.synthdyad.rig import BodyRig, motion_format


def text_split(index: int) -> str:
    """Clip ``index`` shows gesture index % G, instance r = index // G; instances 8 and 9
    of every 10 go to val and test, so every gesture appears in every split."""
    r = (index // len(GESTURES)) % 10
    return "val" if r == 8 else "test" if r == 9 else "train"


def build_synthdyad_text(
    root: Any,
    seed: int = 0,
    n_clips: int = 640,
    n_export: int = 2,
    progress: bool = True,
) -> dict[str, Any]:
    """Generate the text-motion corpus into ``root``.

    Each clip shows one semantic gesture (round-robin over :data:`GESTURES`). Captions:
    train clips list the train paraphrases of the three kinds, val/test clips the held-out
    paraphrase of each kind. Audio features are N(0, 1) noise, as the paper trains the
    ControlNet with a noise-filled audio channel (the data module redraws it per sample).
    """
    from pathlib import Path

    from tqdm.auto import tqdm

    root = Path(root)
    fmt = motion_format()
    rig = BodyRig(fmt.skeleton)
    names = list(GESTURES)
    clips = []
    for i in tqdm(range(int(n_clips)), desc="synthdyad_text clips", disable=not progress):
        name = names[i % len(names)]
        vec, truth = make_gesture_clip(seed, i, name, rig, fmt)
        split = text_split(i)
        caps = gesture_captions(name, truth["side"], heldout=split != "train")
        noise = (
            np.random.default_rng([int(seed), 0xA0D10, i])
            .standard_normal((2, CLIP_LEN, FEATURES_PER_STREAM))
            .astype(np.float32)
        )
        clips.append(
            Clip(
                f"g{i:05d}_{name}",
                split,
                vec,
                noise[0],
                noise[1],
                label=name,
                captions=caps,
                meta={"gesture": truth},
            )
        )
    table = {
        g: {
            k: {
                "train": [t for j, t in enumerate(s.captions[k]) if j != HELD_OUT_PARAPHRASE],
                "heldout": [s.captions[k][HELD_OUT_PARAPHRASE]],
            }
            for k in CAPTION_KINDS
        }
        for g, s in GESTURES.items()
    }
    config = {
        "corpus": "synthdyad_text",
        "seed": int(seed),
        "n_clips": int(n_clips),
        "generator_version": GENERATOR_VERSION,
    }
    exports = [c for c in clips if c.split == "test"][:n_export]
    manifest = write_clips(
        root,
        clips,
        corpus="synthdyad_text",
        motion_format=fmt.to_dict(),
        config=config,
        extra={
            "gestures": names,
            "gesture_captions": table,
            "audio": "gaussian_noise",
            "export": [c.clip_id for c in exports],
        },
    )
    (root / "export").mkdir(exist_ok=True)
    for c in exports:
        write_bvh(root / "export" / f"{c.clip_id}.bvh", vectors_to_bvh(c.motion, fmt))
    return manifest
