"""Settings every layer shares, each defined here and nowhere else.

YAML configs cannot import Python, so where a config repeats one of these values a test
(``tests/core/test_core.py``) reads the YAML and compares it with the constant here.
"""

from __future__ import annotations

import os
from pathlib import Path

VERSION = "0.1.0"
"""Library version, recorded in every exported model's ``meta``."""

FPS = 30
"""Frame rate of every motion and feature stream in the library."""

FEATURES_PER_STREAM = 181
"""Audio features per frame of one speaker (layout in :mod:`proact.audio.layout`)."""

AUDIO_DIM = 2 * FEATURES_PER_STREAM
"""Audio features per frame the generator sees: agent then user, 362."""

CLIP_LEN = 150
"""Frames per corpus clip (5 s at 30 fps)."""

DEFAULT_WINDOW = 60
"""Frames one streaming chunk samples (the paper's 2 s window)."""

DEFAULT_OVERLAP = 30
"""Frames of each window that are the cached end of the previous one (the paper's 1 s)."""

DEFAULT_CHUNK_FRAMES = DEFAULT_WINDOW - DEFAULT_OVERLAP
"""New frames per streaming chunk (1 s): the runtime's default chunk, the seam metric's period."""

DEFAULT_TEMPOGRAM = "causal"
"""Tempogram window of the audio features: ``causal`` (ends at the current frame, ~0.2 s of
feature look-ahead in all) or ``centered`` (librosa's centred window, ~2.1 s). Corpora,
checkpoints and the runtime record it; the runtime refuses a checkpoint trained on the other."""

DEFAULT_FLOW_STEPS = 50
"""Euler steps of the flow-matching sampler."""

DEFAULT_DDIM_STEPS = 200
"""DDIM steps of the diffusion baseline."""

TEXT_DIM = 384
"""Features per token of the default text encoder (all-MiniLM-L6-v2), the ControlNet's and the
retrieval model's text input."""

DEFAULT_BENCH_SUITE = "proactbench_v1"
"""The ProActBench suite shipped in ``proact/bench/suites/`` that the bench runs by default."""

CONFIG_DIR = Path(os.environ.get("PROACT_CONFIG_DIR", Path(__file__).resolve().parents[2] / "configs"))
"""The Hydra config tree: ``configs/`` of the checkout, or ``$PROACT_CONFIG_DIR`` outside one."""
