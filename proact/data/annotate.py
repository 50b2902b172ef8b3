"""The data side of re-annotating gesture clips with a vision LLM (paper Appendix B): what a
clip to caption is, the rules every answer must pass, the resumable cache and the frames.

The job that sends the clips to a model, :func:`proact.eval.annotate.annotate`, sits above
the cognitive layer (it drives an :class:`~proact.cognitive.llm.base.LLMBackend`), since
data never imports cognitive. Each clip is rendered to a few skeleton frames, sent with its
category metadata, and answered with three one-sentence captions as JSON:

- ``intent``: what the gesture communicates,
- ``pose``: the body configuration at the gesture's peak,
- ``motion``: how the body moves over the clip.

Every answer is validated in code, not only asked for in the prompt: each caption is one
sentence, starts with "The person" or "The individual", and names the side ("left" or
"right") whenever the clip's metadata is lateralised. A rejected answer is retried with
the validation error fed back; a clip that still fails is recorded as failed and retried on
the next run. Accepted captions are appended to a JSONL cache as they arrive, so an
interrupted run resumes without paying for finished clips; token usage is summed per run.
"""

from __future__ import annotations

import io
import json
import logging
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from proact._lazy import require
from proact.errors import DataError

log = logging.getLogger(__name__)

CAPTION_KEYS = ("intent", "pose", "motion")
SUBJECTS = ("The person", "The individual")
CAPTION_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {k: {"type": "string"} for k in CAPTION_KEYS},
    "required": list(CAPTION_KEYS),
    "additionalProperties": False,
}

SYSTEM_PROMPT = """You write motion captions for a gesture dataset.
You see frames sampled in time order from a stick-figure rendering of one gesture clip,
plus the gesture's catalogue entry. Answer with a JSON object with three fields, each a
single sentence in plain English:
- "intent": the communicative purpose of the gesture;
- "pose": the body configuration at the most expressive moment;
- "motion": how the body parts move over the clip, in order.
Rules: every sentence starts with "The person" or "The individual"; exactly one sentence
per field, ending with a period; name the left or right hand, arm or side whenever the
gesture uses one side; describe only what is visible, without guessing speech content."""

_SENT_END = re.compile(r"[.!?](?=\s+\S)")
_SIDE = re.compile(r"\b(left|right)\b", re.I)


@dataclass
class AnnotationItem:
    """One clip to caption: frames as JPEG bytes and its catalogue metadata."""

    clip_id: str
    frames: list[bytes]
    metadata: dict[str, str]

    @property
    def lateral(self) -> bool:
        return any(_SIDE.search(str(v)) for v in self.metadata.values())


def check_captions(captions: Any, lateral: bool) -> dict[str, str]:
    """Validate one answer; returns the cleaned captions or raises ValueError saying why."""
    if not isinstance(captions, dict):
        raise ValueError("answer is not a JSON object")
    out = {}
    for k in CAPTION_KEYS:
        s = captions.get(k)
        if not isinstance(s, str) or not s.strip():
            raise ValueError(f"field {k!r} is missing or empty")
        s = " ".join(s.split())
        if not s.endswith("."):
            s += "."
        if _SENT_END.search(s):
            raise ValueError(f"field {k!r} has more than one sentence: {s!r}")
        if not s.startswith(SUBJECTS):
            raise ValueError(f"field {k!r} must start with 'The person' or 'The individual': {s!r}")
        out[k] = s
    if lateral and not any(_SIDE.search(out[k]) for k in ("pose", "motion")):
        raise ValueError("the gesture is one-sided but neither 'pose' nor 'motion' names left or right")
    return out


def read_cache(path: str | Path) -> dict[str, dict[str, Any]]:
    """Accepted records by clip id; a torn last line (killed mid-write) is ignored."""
    p = Path(path)
    if not p.exists():
        return {}
    out: dict[str, dict[str, Any]] = {}
    lines = p.read_text().splitlines()
    for i, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if i == len(lines):
                log.warning("%s: ignoring a torn last line (interrupted write)", p)
                continue
            raise DataError(p, f"line {i}: not JSON") from None
        if not isinstance(rec, dict) or "clip_id" not in rec or "captions" not in rec:
            raise DataError(p, f"line {i}: record lacks clip_id/captions")
        out[rec["clip_id"]] = rec
    return out


def skeleton_frames_jpeg(
    positions: np.ndarray, parents: Sequence[int], n_frames: int = 6, size: int = 256, up_axis: int = 1
) -> list[bytes]:
    """``n_frames`` evenly spaced frames of ``positions (T, J, 3)`` as front-view JPEG bytes.

    Viewed from the front: a character facing +Z (Y up) has its left side at +X, which a
    camera on the +Z axis sees on the image's right, as in a video of a person facing it.
    """
    require("matplotlib", "rendering clips for annotation")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = np.asarray(positions, dtype=np.float64)
    horiz = 0
    lo, hi = p.reshape(-1, 3).min(0), p.reshape(-1, 3).max(0)
    span = float(max(hi[horiz] - lo[horiz], hi[up_axis] - lo[up_axis])) / 2 + 0.05
    cx, cy = (hi[horiz] + lo[horiz]) / 2, (hi[up_axis] + lo[up_axis]) / 2
    out = []
    for t in np.linspace(0, len(p) - 1, n_frames).round().astype(int):
        fig = plt.figure(figsize=(size / 100, size / 100), dpi=100)
        ax = fig.add_axes((0, 0, 1, 1))
        ax.set_xlim(cx - span, cx + span)
        ax.set_ylim(cy - span, cy + span)
        ax.axis("off")
        for j, par in enumerate(parents):
            if par >= 0:
                ax.plot(
                    [p[t, par, horiz], p[t, j, horiz]], [p[t, par, up_axis], p[t, j, up_axis]], "k-", lw=2
                )
        buf = io.BytesIO()
        fig.savefig(buf, format="jpeg")
        plt.close(fig)
        out.append(buf.getvalue())
    return out
