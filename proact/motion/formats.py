"""The motion-format registry: one lookup from a stored ``motion_format`` dict to its object.

Checkpoints (``model.pt``), corpora (``manifest.json``) and the generator all record their
motion format as ``to_dict()`` output with a ``kind``; :func:`get_motion_format` is the one
place that turns such a dict back into a format object, for the human formats and the G1.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from os import PathLike
from typing import Any

from proact.errors import MotionError
from proact.motion.g1_format import G1MotionFormat
from proact.motion.representation import MotionFormat

# formats whose vectors are parameters of a body model the library has no skeleton for (e.g.
# Photoreal's native 104-d body-model parameters): they load as None, meaning "vectors only"
PARAMETER_KINDS: frozenset[str] = frozenset({"params"})

MOTION_FORMATS: dict[str, Callable[..., Any]] = {
    MotionFormat.kind: MotionFormat.from_dict,
    G1MotionFormat.kind: G1MotionFormat.from_dict,
}


def get_motion_format(spec: Any, path: str | PathLike[str] | None = None) -> Any:
    """The format object of ``spec``: a stored ``motion_format`` dict, or a format object
    (returned as it is). ``None`` for parameter formats (``kind: params``).

    A dict without ``kind`` is a human format (files written before kinds were stored).

    Raises:
        MotionError: ``spec`` is not a dict or its ``kind`` is not registered (names ``path``).
    """
    if hasattr(spec, "to_dict") and hasattr(spec, "kind"):
        return spec
    if not isinstance(spec, Mapping):
        raise MotionError(path, f"a motion format is a dict with a 'kind', got {type(spec).__name__}")
    kind = spec.get("kind", MotionFormat.kind)
    if kind in PARAMETER_KINDS:
        return None
    build = MOTION_FORMATS.get(kind)
    if build is None:
        raise MotionError(
            path,
            f"unknown motion format kind {kind!r}; known: {sorted(MOTION_FORMATS) + sorted(PARAMETER_KINDS)}",
        )
    return build(dict(spec), path)
