"""Reading the motion service's request bodies: a size limit, JSON parsed off the event loop,
and strict field types, each fault a typed error naming the field.

A field error is an HTTP 422 with ``{"error": "<field>: <problem>", "field": "<field>"}``;
a body over the service's ``max_body_bytes`` is an HTTP 413 (:class:`BodyTooLarge`), decided
from ``Content-Length`` when the client sends one and else while the body streams in, so an
oversized body is never held whole. JSON's numbers are kept as JSON wrote them: ``16000``
is an integer, ``16000.0``, ``1e23``, ``"16000"``, ``true`` and ``NaN`` are not (Python's
``json`` reads ``true`` as a ``bool``, which is an ``int`` subclass: refused explicitly).
"""

from __future__ import annotations

import base64
import binascii
import io
import json
import math
from typing import Any

import numpy as np

from proact.errors import ConfigError

#: the largest integer a JSON client in any language can send exactly (2**53 - 1)
JSON_MAX_INT = 2**53 - 1


class FieldError(ConfigError):
    """A request field that is missing, of the wrong type or out of range (HTTP 422)."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}")
        self.field = field


class BodyTooLarge(ConfigError):
    """A request body over the service's limit (HTTP 413)."""

    def __init__(self, size: int | None, limit: int) -> None:
        got = f"{size} bytes" if size is not None else "more"
        super().__init__(f"body: {got} is over the service's limit of {limit} bytes (max_body_bytes)")


async def read_body(request: Any, limit: int) -> bytes:
    """The raw body of ``request`` (a Starlette Request), at most ``limit`` bytes."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise BodyTooLarge(int(declared), limit)
    parts, n = [], 0
    async for part in request.stream():
        n += len(part)
        if n > limit:
            raise BodyTooLarge(None, limit)
        parts.append(part)
    return b"".join(parts)


def parse_object(raw: bytes) -> dict:
    """A JSON object from ``raw`` (runs in a worker thread: a large body must not stall the loop)."""
    try:
        doc = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FieldError("body", f"not JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise FieldError("body", f"expected a JSON object, got {type(doc).__name__}")
    return doc


def strict_int(body: dict, name: str, lo: int = 1, hi: int = JSON_MAX_INT, where: str = "") -> int:
    """``body[name]`` as a JSON integer in ``[lo, hi]`` (no bool, float, string or null)."""
    field = f"{where}{name}"
    if name not in body:
        raise FieldError(field, "missing (an integer is required)")
    v = body[name]
    if isinstance(v, bool) or not isinstance(v, int):
        shown = "NaN" if isinstance(v, float) and math.isnan(v) else repr(v)
        raise FieldError(field, f"expected an integer, got {shown} ({type(v).__name__})")
    if not lo <= v <= hi:
        raise FieldError(field, f"{v} is outside [{lo}, {hi}]")
    return v


def one_of(
    body: dict, name: str, choices: tuple[str, ...], default: str | None = None, where: str = ""
) -> str:
    """``body[name]``, a string among ``choices`` (``default`` when absent and one is given)."""
    field = f"{where}{name}"
    if name not in body and default is not None:
        return default
    v = body.get(name)
    if not isinstance(v, str) or v not in choices:
        raise FieldError(field, f"{v!r}; expected one of {', '.join(choices)}")
    return v


def b64_field(body: dict, name: str, where: str = "") -> bytes:
    """``body[name]`` decoded from base64 (a string of valid base64)."""
    field = f"{where}{name}"
    v = body.get(name)
    if not isinstance(v, str):
        raise FieldError(field, f"expected a base64 string, got {type(v).__name__}")
    try:
        return base64.b64decode(v, validate=True)
    except (binascii.Error, ValueError) as exc:
        raise FieldError(field, f"not base64 ({exc})") from None


def pcm16_samples(raw: bytes, field: str = "pcm16") -> np.ndarray:
    """Float samples in [-1, 1) of little-endian 16-bit mono PCM."""
    if len(raw) % 2:
        raise FieldError(field, f"{len(raw)} bytes, not whole 16-bit samples")
    return np.frombuffer(raw, "<i2").astype(np.float32) / 32768.0


def wav_samples(raw: bytes, field: str) -> tuple[np.ndarray, int]:
    """(mono float32 samples, sample rate) of a WAV file's bytes (channels averaged)."""
    import soundfile as sf

    try:
        x, sr = sf.read(io.BytesIO(raw), dtype="float32", always_2d=True)
    except (RuntimeError, sf.LibsndfileError) as exc:
        raise FieldError(field, f"not a readable WAV file ({exc})") from None
    if not len(x):
        raise FieldError(field, "a WAV file without samples")
    return x.mean(axis=1).astype(np.float32), int(sr)


def resample_to(x: np.ndarray, sr: int, target: int) -> np.ndarray:
    """``x`` at ``sr`` -> ``target`` Hz with scipy's polyphase filter (what
    :mod:`proact.audio.resample` uses for the feature rate)."""
    if sr == target:
        return x
    from fractions import Fraction

    from scipy.signal import resample_poly

    f = Fraction(target, sr)
    return resample_poly(x, f.numerator, f.denominator).astype(np.float32)
