"""Observations the Cognitive System reads: timestamped transcript turns and camera frames.

* :class:`TranscriptTurn`: ``t`` seconds since session start, speaker, text.
* :class:`Frame`: ``t``, JPEG bytes and/or a scene caption (at least one).
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator


class TranscriptTurn(BaseModel):
    """One timestamped speaker turn. ``speaker`` is "user", "agent" or another name."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    t: float = Field(ge=0.0, description="seconds since session start")
    speaker: str = Field(min_length=1)
    text: str

    def line(self) -> str:
        return f"[{self.t:6.1f}s] {self.speaker}: {self.text}"


class Frame(BaseModel):
    """One camera frame: JPEG bytes, a scene caption, or both (at least one)."""

    model_config = ConfigDict(frozen=True, extra="forbid", ser_json_bytes="base64", val_json_bytes="base64")
    t: float = Field(ge=0.0)
    jpeg: bytes | None = None
    caption: str | None = None

    @model_validator(mode="after")
    def _has_content(self) -> Frame:
        if self.jpeg is None and not self.caption:
            raise ValueError("a frame needs JPEG bytes or a caption")
        if self.jpeg is not None and not self.jpeg.startswith(b"\xff\xd8"):
            raise ValueError("frame jpeg does not start with the JPEG SOI marker")
        return self
