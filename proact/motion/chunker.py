"""The one feature-chunk buffer: two feature streams in, whole chunks out.

Feature frames of the agent and the user streams arrive in blocks of any length (an
incremental extractor releases a frame once its look-ahead is final); a chunk of ``n`` frames
of both streams is ready once both hold ``n`` pending frames. Frames are never dropped or
reordered: after pushing ``T`` frames of each stream, ``T // n`` chunks have come out and
``T mod n`` frames are pending. The streaming generator (:meth:`StreamingGenerator.push`)
and the runtime's feature chunker (:mod:`proact.runtime.chunker`) both buffer through it.
"""

from __future__ import annotations

import numpy as np

from proact.core.constants import FEATURES_PER_STREAM
from proact.errors import ConfigError


class ChunkBuffer:
    """Pending feature frames of both streams, cut into chunks of ``n`` frames.

    Args:
        n: frames per chunk (> 0).
        limit: stop after this many chunks (``None``: no limit); the frames after the last
            chunk stay pending.
    """

    def __init__(self, n: int, limit: int | None = None, dim: int = FEATURES_PER_STREAM) -> None:
        if n <= 0:
            raise ConfigError(f"ChunkBuffer: frames per chunk must be > 0, got {n}")
        self.n, self.limit = int(n), limit
        self._a = np.zeros((0, dim), np.float32)
        self._u = np.zeros((0, dim), np.float32)
        self.emitted = 0

    @property
    def pending(self) -> int:
        """Frames waiting in the shorter stream."""
        return min(len(self._a), len(self._u))

    def push(self, agent: np.ndarray, user: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Append frames of both streams -> the chunks ``(agent (n, F), user (n, F))`` now whole."""
        self._a, self._u = np.concatenate([self._a, agent]), np.concatenate([self._u, user])
        out = []
        while self.pending >= self.n and (self.limit is None or self.emitted < self.limit):
            out.append((self._a[: self.n], self._u[: self.n]))
            self._a, self._u = self._a[self.n :], self._u[self.n :]
            self.emitted += 1
        return out
