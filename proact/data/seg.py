"""SeG (Semantic Gesticulator) BVH folder + ``SeG_list.xlsx`` -> text-motion clips.

SeG is licensed for non-commercial research without redistribution: nothing here ships
any of it; tests write BVH and xlsx files in the same layout.

Layout facts (REFERENCE section 1): 60 fps BVH, 51 joints, Y-up centimetres; the sheet has
two rows of notes, a header in row 3, then one row per gesture type with columns
``Semantics-Aware Index``, ``Copyright Source``, ``Label`` (e.g. ``ARM FLEX [1]``),
``Description``, ``Contextual Meaning``, ``Example``. A label maps to files by dropping
" [n]", turning spaces and "-" into "_", removing "'" and ",", and appending ``-k.bvh``;
k is not always contiguous, and a few files carry no suffix at all.

Clips become 150-frame text-motion clips at 30 fps with Gaussian-noise audio features,
as the paper trains the ControlNet (the audio channel is noise for every sample). Clips
shorter than 150 frames are padded by holding the last pose; the padding is counted in
the clip meta and logged, never hidden.
"""

from __future__ import annotations

import json
import logging
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from proact._lazy import require
from proact.core.constants import CLIP_LEN, FPS
from proact.data.bvh.convert import bvh_to_vectors
from proact.data.bvh.parse import read_bvh
from proact.errors import DataError

log = logging.getLogger(__name__)

HEADER_ROW = 3
COLUMNS = (
    "Semantics-Aware Index",
    "Copyright Source",
    "Label",
    "Description",
    "Contextual Meaning",
    "Example",
)
CAPTION_KEYS = ("intent", "pose", "motion")


@dataclass
class SegEntry:
    """One sheet row and the BVH files it maps to."""

    index: str
    label: str
    description: str
    contextual_meaning: str
    example: str
    row: int
    files: list[Path] = field(default_factory=list)

    @property
    def stem(self) -> str:
        return label_to_stem(self.label)


def label_to_stem(label: str) -> str:
    """``"ARM FLEX [1]"`` -> ``"ARM_FLEX"``; ``"Don't-know, maybe"`` -> ``"Dont_know_maybe"``."""
    s = re.sub(r"\s*\[\d+\]\s*$", "", label.strip())
    s = s.replace("'", "").replace(",", "")
    return re.sub(r"[\s\-]+", "_", s)


def read_sheet(path: str | Path) -> list[SegEntry]:
    """Parse ``SeG_list.xlsx``; unreadable files and bad rows raise naming file and row."""

    openpyxl = require("openpyxl", "reading SeG_list.xlsx")
    p = Path(path)
    if not p.exists():
        raise DataError(p, "SeG sheet does not exist")
    try:
        wb = openpyxl.load_workbook(p, read_only=True, data_only=True)
    except Exception as exc:  # openpyxl raises zipfile/KeyError/... on corrupt files
        raise DataError(p, f"not a readable xlsx workbook ({type(exc).__name__}: {exc})") from None
    ws = wb.worksheets[0]
    rows = list(ws.iter_rows(values_only=True))
    wb.close()
    if len(rows) < HEADER_ROW:
        raise DataError(p, f"row {HEADER_ROW}: header row missing ({len(rows)} rows in the sheet)")
    header = [str(c).strip() if c is not None else "" for c in rows[HEADER_ROW - 1]]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise DataError(p, f"row {HEADER_ROW}: header lacks columns {missing}")
    col = {c: header.index(c) for c in COLUMNS}
    entries = []
    for r, values in enumerate(rows[HEADER_ROW:], start=HEADER_ROW + 1):
        if values is None or all(v is None or str(v).strip() == "" for v in values):
            continue
        label = values[col["Label"]]
        if label is None or not str(label).strip():
            raise DataError(p, f"row {r}: empty Label")
        idx = values[col["Semantics-Aware Index"]]
        entries.append(
            SegEntry(
                index=str(idx).strip().zfill(4) if idx is not None else "",
                label=str(label).strip(),
                description=str(values[col["Description"]] or "").strip(),
                contextual_meaning=str(values[col["Contextual Meaning"]] or "").strip(),
                example=str(values[col["Example"]] or "").strip(),
                row=r,
            )
        )
    if not entries:
        raise DataError(p, "sheet has a header but no gesture rows")
    return entries


def match_files(entries: list[SegEntry], bvh_dir: str | Path) -> tuple[list[SegEntry], list[Path]]:
    """Attach BVH files to sheet rows: ``<stem>-k.bvh`` for any k, or ``<stem>.bvh``.

    Returns the entries and the BVH files no row claimed (reported, not dropped silently).
    Matching is case-insensitive because the sheet's capitalisation is not reliable.
    """
    root = Path(bvh_dir)
    if not root.is_dir():
        raise DataError(root, "SeG BVH folder does not exist")
    files = sorted(root.glob("*.bvh"))
    by_stem: dict[str, list[Path]] = {}
    for f in files:
        m = re.match(r"^(.*?)(?:-(\d+))?$", f.stem)
        assert m is not None  # the pattern matches any string
        by_stem.setdefault(m.group(1).lower(), []).append(f)
    claimed: set[Path] = set()
    for e in entries:
        e.files = sorted(by_stem.get(e.stem.lower(), []), key=lambda f: _suffix_k(f))
        claimed.update(e.files)
    unclaimed = [f for f in files if f not in claimed]
    if unclaimed:
        log.warning("%d SeG BVH files match no sheet label (first: %s)", len(unclaimed), unclaimed[0].name)
    return entries, unclaimed


def _suffix_k(f: Path) -> int:
    m = re.search(r"-(\d+)$", f.stem)
    return int(m.group(1)) if m else 0


def load_captions(path: str | Path | None) -> dict[str, dict[str, str]]:
    """Captions from the annotation cache (``data_prep/annotate_seg.py``): clip id ->
    ``{"intent", "pose", "motion"}``. Missing file -> empty (clips fall back to the sheet)."""
    if path is None:
        return {}
    p = Path(path)
    if not p.exists():
        return {}
    out = {}
    for i, line in enumerate(p.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
            out[rec["clip_id"]] = {k: rec["captions"][k] for k in CAPTION_KEYS}
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            raise DataError(p, f"line {i}: malformed caption record ({exc})") from None
    return out


def sheet_captions(e: SegEntry) -> dict[str, str]:
    """Fallback captions from the sheet when a clip has not been re-annotated yet."""
    desc = e.description.rstrip(".") or e.stem.replace("_", " ").lower()
    meaning = e.contextual_meaning.rstrip(".") or desc
    return {
        "intent": f"The person gestures to convey {meaning.lower()}.",
        "pose": f"The person performs the {e.stem.replace('_', ' ').lower()} gesture.",
        "motion": f"The person {desc[0].lower() + desc[1:]}." if desc else "The person gestures.",
    }


def bvh_to_clips(path: Path, fmt, clip_len: int = CLIP_LEN, fps: int = FPS) -> tuple[list[np.ndarray], int]:
    """One SeG BVH -> motion windows ``(clip_len, D)`` in ``fmt`` at ``fps``.

    Returns the windows and the number of padded frames. Long files give consecutive
    windows with a final window aligned to the end (overlap instead of dropping frames).
    """

    # SeG files are in centimetres at 60 fps; bvh_to_vectors resamples (slerp) and scales

    # SeG files are in centimetres at 60 fps; bvh_to_vectors resamples (slerp) and scales
    x, _ = bvh_to_vectors(read_bvh(path), fmt, scale=0.01, fps=fps)
    t = len(x)
    if t < clip_len:
        pad = clip_len - t
        x = np.concatenate([x, np.repeat(x[-1:], pad, axis=0)])
        # a held pose has zero root velocity
        x[t:, -3:] = 0.0
        return [x.astype(np.float32)], pad
    starts = list(range(0, t - clip_len + 1, clip_len))
    if starts[-1] + clip_len < t:
        starts.append(t - clip_len)
    return [x[s : s + clip_len].astype(np.float32) for s in starts], 0


def assign_split(clip_index: int, n_files: int, seed: int = 0) -> str:
    """Per gesture type: one file to test and one to val when it has >= 3 files, so every
    gesture type is seen in training and the test set holds unseen takes."""
    if n_files >= 3:
        return "test" if clip_index == n_files - 1 else "val" if clip_index == n_files - 2 else "train"
    return "train"
