"""End-to-end audio -> motion latency, measured from stamps.

Definition (the figure every runtime report gives): motion frame ``g`` shows what the
agent does at audio time ``g / 30`` s. Its latency is the time it *played* (was handed to
the motion sinks) minus the time the audio block holding that instant *arrived* at the
runtime. Both stamps are taken on the runtime's own clock:

- ``wall``: ``time.perf_counter`` when the block was released to the runtime and when the
  playback task published the frame;
- ``fast``: the replayed real-time schedule (block ``i`` arrives when its last sample is
  due, a frame plays at its playback slot), built from the measured compute times.

Frames a late chunk did not deliver (the last frame held in their place) played nothing
new and are left out; their count is in the report as dropped frames. The median and p95
run over every frame that played. The sum it measures is the feature look-ahead, the
wait for a whole chunk of frames, the generation budget and the feed granularity.
"""

from __future__ import annotations

import numpy as np


class LatencyStamps:
    """Arrival stamps of audio blocks and play stamps of motion frames.

    Args:
        feed_frames: frames of audio per block (block ``i`` holds frames
            ``i * feed_frames .. (i + 1) * feed_frames - 1``).
    """

    def __init__(self, feed_frames: int) -> None:
        self.feed_frames = int(feed_frames)
        self._arrive: dict[int, float] = {}
        self._played: list[tuple[int, float]] = []

    def audio(self, block: int, t: float) -> None:
        """Block ``block`` arrived at ``t`` (s); a block is stamped once, the first time."""
        self._arrive.setdefault(int(block), float(t))

    def played(self, frame: int, t: float) -> None:
        """Motion frame ``frame`` (global index) was published at ``t`` (s)."""
        self._played.append((int(frame), float(t)))

    def latencies(self) -> np.ndarray:
        """(n,) seconds from arrival to play of every played frame whose block was stamped."""
        out = [
            t - self._arrive[g // self.feed_frames]
            for g, t in self._played
            if g // self.feed_frames in self._arrive
        ]
        return np.asarray(out, np.float64)

    def summary(self) -> dict[str, float | int]:
        """median, p95, min, max (s) and the number of frames measured (0: all NaN)."""
        lat = self.latencies()
        if not len(lat):
            nan = float("nan")
            return {"median_s": nan, "p95_s": nan, "min_s": nan, "max_s": nan, "frames": 0}
        return {
            "median_s": float(np.median(lat)),
            "p95_s": float(np.percentile(lat, 95)),
            "min_s": float(lat.min()),
            "max_s": float(lat.max()),
            "frames": int(len(lat)),
        }
