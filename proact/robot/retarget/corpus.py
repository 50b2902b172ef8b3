"""A human clip corpus retargeted clip by clip into a G1 corpus in the shared clip layout."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from proact.data.clips import SPLITS, Clip, load_clips, read_manifest, write_clips
from proact.errors import DataError
from proact.motion.g1_format import G1MotionFormat
from proact.motion.representation import MotionFormat
from proact.robot.retarget.config import RetargetConfig, RetargetResult
from proact.robot.retarget.solver import Retargeter


def retarget_corpus(
    src: Any,
    out: Any,
    cfg: RetargetConfig | None = None,
    *,
    corpus: str | None = None,
    max_clips: int | None = None,
    mjcf: str | None = None,
    progress: bool = True,
) -> tuple[dict[str, Any], list[tuple[Any, RetargetResult]]]:
    """Retarget every clip of a human clip corpus (:mod:`proact.data.clips`) to the G1.

    Audio, captions, labels and splits are copied; motion becomes :class:`G1MotionFormat`
    vectors (D = 29) and each clip's ``meta["retarget"]`` holds its check figures.
    Returns the new manifest and the (clip, result) pairs.
    """

    src, out = Path(src), Path(out)
    manifest = read_manifest(src)
    fmt_d = manifest["motion_format"]
    if fmt_d.get("kind", MotionFormat.kind) != MotionFormat.kind:
        raise DataError(
            src / "manifest.json", f"motion format {fmt_d.get('kind')!r} is not a human skeleton format"
        )
    fmt = MotionFormat.from_dict(fmt_d, src / "manifest.json")
    cfg = cfg or RetargetConfig()
    rt = Retargeter(fmt.skeleton, cfg, mjcf=mjcf)
    clips = [c for split in SPLITS if split in manifest["splits"] for c in load_clips(src, split)]
    if max_clips is not None:
        clips = clips[: int(max_clips)]
    if not clips:
        raise DataError(src, "corpus has no clips")
    it: Any = clips
    if progress:
        from tqdm import tqdm

        it = tqdm(clips, desc=f"retarget {src.name}", unit="clip")
    pairs: list[tuple[Any, RetargetResult]] = []
    new: list[Any] = []
    for c in it:
        r = rt.retarget_vectors(c.motion, fmt)
        pairs.append((c, r))
        meta = dict(c.meta)
        meta["retarget"] = {k: (round(v, 6) if isinstance(v, float) else v) for k, v in r.summary().items()}
        new.append(
            Clip(c.clip_id, c.split, r.motion(), c.audio_agent, c.audio_user, c.label, list(c.captions), meta)
        )
    name = corpus or f"{manifest.get('corpus', src.name)}_g1"
    cfg_d = {k: v for k, v in vars(cfg).items()}
    out_manifest = write_clips(
        out, new, corpus=name, motion_format=G1MotionFormat.for_robot(cfg.robot).to_dict(),
        config={"source": str(manifest.get("corpus", src.name)), "retarget": json_safe(cfg_d),
                "max_clips": max_clips, "source_config": manifest.get("config", {})},
        clip_len=int(manifest["clip_len"]), feature_dim=int(manifest["feature_dim"]),
    )  # fmt: skip
    return out_manifest, pairs


def json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x
