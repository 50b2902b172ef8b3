"""The typed error hierarchy.

Every error raised on bad input names *what* was wrong (the file, case, field, joint or
step) and *why*, so a user can fix the input without reading the code.
"""

from __future__ import annotations

from os import PathLike


class ProactError(Exception):
    """Base class of every error the library raises on purpose."""


class MissingExtraError(ProactError, ImportError):
    """An optional dependency is not installed; the message names the extra."""

    def __init__(self, module: str, extra: str, feature: str | None = None) -> None:
        what = f" for {feature}" if feature else ""
        super().__init__(
            f"'{module}' is needed{what} but is not installed. "
            f"Install the extra: pip install 'proact[{extra}]'"
        )
        self.module = module
        self.extra = extra


class DataError(ProactError, ValueError):
    """Input data is unreadable or inconsistent.

    Args:
        path: the offending file or folder (or ``None`` for in-memory input).
        reason: what is wrong with it, in words.
    """

    def __init__(self, path: str | PathLike[str] | None, reason: str) -> None:
        self.path = None if path is None else str(path)
        self.reason = reason
        where = f"{self.path}: " if self.path is not None else ""
        super().__init__(f"{where}{reason}")


class BVHError(DataError):
    """A BVH file is malformed (header, channel counts, frame data)."""


class AudioError(DataError):
    """An audio file is truncated, corrupt, of the wrong rate or channel count."""


class MotionError(DataError):
    """Motion data contains NaN/Inf or has the wrong shape for its format."""


class CaseError(DataError):
    """A benchmark case fails schema validation; the message names case and field."""


class ConfigError(ProactError, ValueError):
    """A configuration value is missing, unknown or out of range."""


class GraphMismatchError(ProactError, RuntimeError):
    """A captured CUDA graph's output differs from the eager computation it recorded."""


class CheckpointError(ProactError, ValueError):
    """A checkpoint cannot be loaded into the requested model (preset, format, keys)."""


class TrainingError(ProactError, RuntimeError):
    """Training hit a non-finite loss or batch; the message names the step and batch."""


class LLMError(ProactError, RuntimeError):
    """An LLM backend failed after its retries, or returned unusable output."""


class CassetteMiss(LLMError):
    """A replayed request is not in the cassette (strict/replay mode)."""


class RobotError(ProactError, RuntimeError):
    """The robot model cannot be resolved, or a command/joint is invalid."""


class RetargetError(RobotError):
    """Retargeting input lacks a mapped joint or the solve failed."""


class RatingsError(DataError):
    """A filled-in study sheet has bad answers; ``problems`` lists every one, by row.

    Args:
        path: the sheet.
        problems: one line per bad row ("row 7: strength '3' is not 0, 1 or 2").
    """

    def __init__(self, path: str | PathLike[str] | None, problems: list[str]) -> None:
        self.problems = list(problems)
        super().__init__(path, f"{len(self.problems)} problem(s):\n  " + "\n  ".join(self.problems))
