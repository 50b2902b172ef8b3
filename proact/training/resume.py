"""Which Lightning checkpoint a training run resumes from (``ckpt_path`` / ``auto_resume``)."""

from __future__ import annotations

import logging
from pathlib import Path

from proact.errors import CheckpointError

log = logging.getLogger("proact.train")


def resolve_ckpt_path(ckpt_path: str | None, auto_resume: bool, out_dir: Path) -> str | None:
    """The checkpoint file to resume from, or ``None`` for a fresh run.

    ``ckpt_path``: ``None`` (resume ``out_dir/checkpoints/last.ckpt`` when it exists and
    ``auto_resume``), ``"last"`` (that file, which must exist) or a checkpoint path.
    """
    last = out_dir / "checkpoints" / "last.ckpt"
    if ckpt_path in (None, "", "null"):
        if auto_resume and last.exists():
            log.info("auto-resume: %s exists, continuing from it", last)
            return str(last)
        return None
    if str(ckpt_path) == "last":
        if not last.exists():
            raise CheckpointError(
                f"{last}: ckpt_path=last but this run folder has no last.ckpt "
                "(pass hydra.run.dir=<the run folder to resume>)"
            )
        return str(last)
    p = Path(str(ckpt_path))
    if not p.exists():
        raise CheckpointError(f"{p}: checkpoint to resume from does not exist")
    return str(p)
