"""SeG captions in the authors' ``text.json`` layout.

``text.json`` is a JSON list; each record names one clip and holds all three captions::

    {"file_name": "HAND_WAG-2.bvh", "label": "HAND_WAG",
     "annotation_intent": "...", "annotation_structure_pose": "...",
     "annotation_structure_motion": "..."}

``file_name`` is the basename of a file in ``bvh/`` (``<LABEL>-<k>.bvh``) and ``label`` its
part before the first ``-``. Captions are non-empty strings. A record repeated verbatim is
kept once; conflicting duplicates, missing or unknown keys, and records without a BVH file
are refused naming ``text.json`` and the record; a BVH without a record is refused too
(``unannotated="skip"`` skips and reports it, as the authors' preparation does).
"""

from __future__ import annotations

import json
from pathlib import Path

from proact.errors import DataError

RECORD_KEYS = (
    "file_name",
    "label",
    "annotation_intent",
    "annotation_structure_pose",
    "annotation_structure_motion",
)
#: text.json key -> proact caption kind (proact.data.seg.CAPTION_KEYS order)
CAPTION_FIELDS = {
    "intent": "annotation_intent",
    "pose": "annotation_structure_pose",
    "motion": "annotation_structure_motion",
}


def read_text_json(path: str | Path) -> dict[str, dict[str, str]]:
    """``text.json`` -> clip stem -> {"label", "intent", "pose", "motion"}."""
    p = Path(path)
    if not p.is_file():
        raise DataError(p, "missing: the caption file of the SeG layout")
    try:
        items = json.loads(p.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataError(p, f"not valid UTF-8 JSON: {exc}") from None
    if not isinstance(items, list) or not items:
        raise DataError(p, "must be a non-empty JSON list of per-clip records")
    out: dict[str, dict[str, str]] = {}
    for i, rec in enumerate(items):
        where = f"record {i}"
        if not isinstance(rec, dict):
            raise DataError(p, f"{where}: not an object")
        missing = [k for k in RECORD_KEYS if k not in rec]
        unknown = sorted(set(rec) - set(RECORD_KEYS))
        if missing or unknown:
            raise DataError(p, f"{where}: missing keys {missing}, unknown keys {unknown}")
        bad = [k for k in RECORD_KEYS if not isinstance(rec[k], str) or not rec[k].strip()]
        if bad:
            raise DataError(p, f"{where} ({rec.get('file_name')!r}): {bad} must be non-empty strings")
        fname = rec["file_name"].strip()
        if Path(fname).name != fname or not fname.lower().endswith(".bvh") or "-" not in fname:
            raise DataError(p, f"{where}: file_name {fname!r} must be a basename '<LABEL>-<k>.bvh'")
        stem = fname[:-4]
        if stem.split("-", 1)[0] != rec["label"].strip():
            raise DataError(p, f"{where}: label {rec['label']!r} is not the part of {fname!r} before '-'")
        entry = {"label": rec["label"].strip(), **{k: rec[v].strip() for k, v in CAPTION_FIELDS.items()}}
        if stem in out and out[stem] != entry:
            raise DataError(p, f"{where}: conflicting annotations for {fname!r}")
        out[stem] = entry
    return out


def match_text_layout(
    src: str | Path, unannotated: str = "error"
) -> tuple[list[Path], dict[str, dict[str, str]], list[str]]:
    """``<src>/bvh`` + ``<src>/text.json`` -> (annotated BVH files, captions, skipped stems)."""
    src = Path(src)
    if unannotated not in ("error", "skip"):
        raise DataError(None, f"unannotated must be 'error' or 'skip', got {unannotated!r}")
    bvh_dir = src / "bvh"
    if not bvh_dir.is_dir():
        raise DataError(bvh_dir, "missing folder of the SeG layout (bvh/ and text.json)")
    caps = read_text_json(src / "text.json")
    files = sorted(bvh_dir.iterdir())
    other = [f for f in files if f.suffix.lower() != ".bvh"]
    if other:
        raise DataError(other[0], "not a .bvh file in bvh/")
    stems = {f.stem for f in files}
    orphans = sorted(set(caps) - stems)
    if orphans:
        raise DataError(
            src / "text.json", f"records without a file in bvh/: {orphans[:5]} ({len(orphans)} in all)"
        )
    skipped = [f.stem for f in files if f.stem not in caps]
    if skipped and unannotated == "error":
        raise DataError(
            bvh_dir / f"{skipped[0]}.bvh",
            f"no text.json record ({len(skipped)} unannotated file(s); unannotated=skip skips them)",
        )
    return [f for f in files if f.stem in caps], caps, skipped


__all__ = ["CAPTION_FIELDS", "RECORD_KEYS", "match_text_layout", "read_text_json"]
