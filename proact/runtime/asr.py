"""Transcripts for the cognitive loop: recorded, or from a speech recogniser plug-in.

A recorded session already carries its transcript (turn text stamped with the time it
became available), so the runtime needs no recogniser for recorded input. For live
input, an :class:`ASR` consumes the user's audio incrementally and returns finished turns.
Three engines are wrapped when their package is installed (none is a dependency of the
project; each needs its own model files on disk):

- ``sherpa-onnx`` (the paper's choice: a streaming zipformer transducer),
- ``faster-whisper`` (segment-wise Whisper; turns end at voice-activity pauses),
- ``vosk`` (Kaldi streaming recogniser).

A missing engine raises :class:`~proact.errors.MissingExtraError` naming the package.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from proact.errors import ConfigError, MissingExtraError


@dataclass
class Turn:
    t: float
    speaker: str
    text: str


class ASR(Protocol):
    sample_rate: int

    def accept(self, samples: np.ndarray, t_end: float) -> list[Turn]:
        """Feed float32 mono samples ending at session time ``t_end``; return finished turns."""
        ...

    def finish(self, t_end: float) -> list[Turn]: ...


class RecordedTranscript:
    """Replays a session's transcript: the turns whose time has passed, each once."""

    def __init__(self, turns: list[Any]) -> None:
        self.turns = sorted(turns, key=lambda t: t.t)
        self._i = 0

    def until(self, t: float) -> list[Any]:
        out = []
        while self._i < len(self.turns) and self.turns[self._i].t <= t:
            out.append(self.turns[self._i])
            self._i += 1
        return out


class MissingEngineError(MissingExtraError):
    """An ASR engine's package is not installed (engines are not proact extras)."""

    def __init__(self, package: str) -> None:
        ImportError.__init__(
            self,
            f"the ASR engine needs '{package}', which is not installed: pip install {package} "
            "(and its model files), or run on a recorded session, which needs no ASR",
        )
        self.module, self.extra = package, package


def _need(module: str, package: str) -> Any:
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingEngineError(package) from exc


class VoskASR:
    """Vosk streaming recogniser; ``model_path`` is an unpacked Vosk model folder."""

    def __init__(self, model_path: str, sample_rate: int = 16000, speaker: str = "user") -> None:
        vosk = _need("vosk", "vosk")
        self.sample_rate, self.speaker = sample_rate, speaker
        self._rec = vosk.KaldiRecognizer(vosk.Model(model_path), sample_rate)

    def accept(self, samples: np.ndarray, t_end: float) -> list[Turn]:
        import json

        pcm = (np.clip(samples, -1, 1) * 32767).astype("<i2").tobytes()
        if self._rec.AcceptWaveform(pcm):
            text = json.loads(self._rec.Result()).get("text", "")
            return [Turn(t_end, self.speaker, text)] if text else []
        return []

    def finish(self, t_end: float) -> list[Turn]:
        import json

        text = json.loads(self._rec.FinalResult()).get("text", "")
        return [Turn(t_end, self.speaker, text)] if text else []


class SherpaOnnxASR:
    """sherpa-onnx online transducer; pass the encoder/decoder/joiner/tokens files."""

    def __init__(
        self,
        tokens: str,
        encoder: str,
        decoder: str,
        joiner: str,
        sample_rate: int = 16000,
        speaker: str = "user",
    ) -> None:
        so = _need("sherpa_onnx", "sherpa-onnx")
        self.sample_rate, self.speaker = sample_rate, speaker
        self._rec = so.OnlineRecognizer.from_transducer(
            tokens=tokens,
            encoder=encoder,
            decoder=decoder,
            joiner=joiner,
            sample_rate=sample_rate,
            enable_endpoint_detection=True,
        )
        self._stream = self._rec.create_stream()

    def accept(self, samples: np.ndarray, t_end: float) -> list[Turn]:
        self._stream.accept_waveform(self.sample_rate, np.asarray(samples, np.float32))
        while self._rec.is_ready(self._stream):
            self._rec.decode_stream(self._stream)
        if self._rec.is_endpoint(self._stream):
            text = self._rec.get_result(self._stream).strip()
            self._rec.reset(self._stream)
            return [Turn(t_end, self.speaker, text)] if text else []
        return []

    def finish(self, t_end: float) -> list[Turn]:
        text = self._rec.get_result(self._stream).strip()
        return [Turn(t_end, self.speaker, text)] if text else []


class FasterWhisperASR:
    """faster-whisper on buffered audio, cut into turns at pauses of ``pause_s``."""

    def __init__(
        self,
        model: str = "small",
        sample_rate: int = 16000,
        pause_s: float = 0.6,
        speaker: str = "user",
        energy_threshold: float = 0.01,
    ) -> None:
        fw = _need("faster_whisper", "faster-whisper")
        self.sample_rate, self.speaker, self.pause_s = sample_rate, speaker, pause_s
        self.energy_threshold = energy_threshold
        self._model = fw.WhisperModel(model, device="cpu", compute_type="int8")
        self._buf: list[np.ndarray] = []
        self._silence = 0.0

    def accept(self, samples: np.ndarray, t_end: float) -> list[Turn]:
        x = np.asarray(samples, np.float32)
        self._buf.append(x)
        loud = float(np.sqrt(np.mean(x**2))) > self.energy_threshold if len(x) else False
        self._silence = 0.0 if loud else self._silence + len(x) / self.sample_rate
        if self._silence >= self.pause_s and sum(len(b) for b in self._buf) > self.sample_rate // 2:
            return self.finish(t_end)
        return []

    def finish(self, t_end: float) -> list[Turn]:
        if not self._buf:
            return []
        audio = np.concatenate(self._buf)
        self._buf = []
        segments, _ = self._model.transcribe(audio, language="en")
        text = " ".join(s.text.strip() for s in segments).strip()
        return [Turn(t_end, self.speaker, text)] if text else []


ENGINES = {"vosk": VoskASR, "sherpa-onnx": SherpaOnnxASR, "faster-whisper": FasterWhisperASR}


def build_asr(engine: str, **kwargs: Any) -> ASR:
    if engine not in ENGINES:
        raise ConfigError(
            f"unknown ASR engine {engine!r}; available: {', '.join(ENGINES)} (or use a recorded session)"
        )
    return ENGINES[engine](**kwargs)
