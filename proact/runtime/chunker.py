"""The runtime's feature chunker: a session's two audio streams in feed blocks, whole chunks of
final feature frames out.

Feed block ``i`` holds the samples of session time ``[i * feed_s, (i + 1) * feed_s)``, cut
at ``round(t * sr)`` so that consecutive blocks share no sample and lose none; the last block
ends with the last whole chunk (``n_chunks * chunk_s``). Each block goes through one
incremental extractor per stream (:func:`proact.runtime.factories.feature_extractor` of the
feature ``layout``: :class:`~proact.audio.streaming.StreamingFeatureExtractor` for proact's,
:class:`~proact.audio.official_runtime.OfficialRuntimeFeatures` for the release's; a frame is
released once its look-ahead of ``latency_frames`` frames has arrived), and the
released frames into the one chunk buffer (:class:`~proact.motion.chunker.ChunkBuffer`),
which hands out at most ``n_chunks`` chunks of ``chunk_frames`` frames. With
``feed_s = feed_frames / FPS`` there are ``n_feeds = ceil(n_chunks * chunk_s / feed_s)``
blocks; :meth:`FeatureChunker.flush` releases the look-ahead frames at the end.

Both clocks feed through it; the compute time of the extraction is summed in ``busy_s``
(it is part of the 30 fps path the real-time factor covers).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from proact.core.constants import FPS
from proact.motion.chunker import ChunkBuffer
from proact.runtime.factories import feature_extractor  # the one home of the layout dispatch

Chunk = tuple[np.ndarray, np.ndarray]  # (agent (n, F), user (n, F)) feature frames
#: what a barge-in detector does to a block before extraction: (agent, user) -> agent
Mute = Callable[[np.ndarray, np.ndarray], np.ndarray]


class FeatureChunker:
    """Feed blocks of a ``(2, S)`` session recording -> chunks of final feature frames."""

    def __init__(
        self,
        audio: np.ndarray,
        sr: int,
        chunk_frames: int,
        feed_frames: int,
        n_chunks: int,
        tempogram: str,
        layout: str = "proact",
    ) -> None:
        self.audio, self.sr = audio, int(sr)
        self.n_chunks = int(n_chunks)
        self.feed_s = feed_frames / FPS
        self.session_s = self.n_chunks * chunk_frames / FPS
        self.n_feeds = int(math.ceil(self.session_s / self.feed_s - 1e-9))
        self.agent = feature_extractor(self.sr, layout, tempogram, chunk_frames)
        self.user = feature_extractor(self.sr, layout, tempogram, chunk_frames)
        self.buffer = ChunkBuffer(chunk_frames, limit=self.n_chunks)
        self.busy_s = 0.0

    @property
    def latency_frames(self) -> int:
        """Frames a feature waits for its look-ahead (the extractors' ``latency_frames``)."""
        return int(self.agent.latency_frames)

    def arrival_s(self, i: int) -> float:
        """Session time at which block ``i`` has fully arrived (its end, at most the session's)."""
        return min((i + 1) * self.feed_s, self.session_s)

    def samples(self, i: int) -> Chunk:
        """Samples of block ``i`` of both streams (boundaries rounded once, so no sample is lost)."""
        end = int(round(self.session_s * self.sr))
        a = min(end, int(round(i * self.feed_s * self.sr)))
        b = min(end, int(round((i + 1) * self.feed_s * self.sr)))
        return self.audio[0, a:b], self.audio[1, a:b]

    def feed(self, i: int, mute: Mute | None = None) -> list[Chunk]:
        """Extract block ``i`` (after ``mute``, when a barge-in detector runs) -> the chunks now whole."""
        ya, yu = self.samples(i)
        t0 = time.perf_counter()
        if mute is not None:
            ya = mute(ya, yu)
        fa, fu = self.agent.push(ya), self.user.push(yu)
        self.busy_s += time.perf_counter() - t0
        return self.buffer.push(fa, fu)

    def flush(self) -> list[Chunk]:
        """The end of the session: the extractors release their look-ahead frames."""
        return self.buffer.push(self.agent.flush(), self.user.flush())
