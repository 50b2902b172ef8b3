"""Dialogue judges: is what the robot said the reference content, or anything at all?

Two judges, each labelled in every verdict by its ``kind``:

* :class:`SimilarityJudge` (``minilm-similarity``, the default, offline): sentence embeddings
  from the packaged all-MiniLM-L6-v2 (:class:`proact.motion.text.MiniLMEncoder`), mean-pooled
  over the real tokens and L2-normalised (the model's own sentence pooling), compared by
  cosine. With ``s_ref = cos(said, reference)`` and ``s_fill = max_f cos(said, f)`` over the
  generic fillers of ``configs/bench/behaviour.yaml`` ("Okay.", "How can I help?", ...)::

      right  <=>  s_ref >= min_similarity  and  s_ref > s_fill

  so a filler (which is closest to itself) and off-topic talk (far from the reference) both
  fail, and a paraphrase of the reference passes. ``min_similarity`` and the fillers are
  the YAML's; the README of experiments/proactbench_official gives the similarities they
  were set against.
* :class:`LLMJudge` (``llm-judge``, optional): a model rates the said line against the
  reference on a 1-5 content rubric written for proact (:data:`RUBRIC`), through any
  :class:`proact.cognitive.llm.base.LLMBackend` (a cassette replays it offline); right when
  the rating reaches ``min_rating``.
"""

from __future__ import annotations

import asyncio
import functools
import json
from typing import Any

from proact.cli import load_defaults
from proact.errors import ConfigError

KIND_SIMILARITY = "minilm-similarity"
KIND_LLM = "llm-judge"


class SimilarityJudge:
    """MiniLM cosine similarity to the reference against generic fillers (module docstring)."""

    kind = KIND_SIMILARITY

    def __init__(self, min_similarity: float, fillers: list[str], encoder: Any = None) -> None:
        if not fillers or not all(isinstance(f, str) and f.strip() for f in fillers):
            raise ConfigError("dialogue judge: fillers must be a non-empty list of non-blank strings")
        if not 0.0 < float(min_similarity) < 1.0:
            raise ConfigError(f"dialogue judge: min_similarity must be in (0, 1), got {min_similarity}")
        self.min_similarity = float(min_similarity)
        self.fillers = list(fillers)
        self._encoder = encoder
        self._cache: dict[str, Any] = {}

    def _embed(self, texts: list[str]) -> Any:
        import torch

        todo = [t for t in dict.fromkeys(texts) if t not in self._cache]
        if todo:
            if self._encoder is None:
                from proact.motion.text import MiniLMEncoder

                self._encoder = MiniLMEncoder(cache=False)
            feats, mask = self._encoder.encode(todo)
            m = mask.float().unsqueeze(-1)
            vecs = torch.nn.functional.normalize((feats * m).sum(1) / m.sum(1).clamp(min=1.0), dim=-1)
            self._cache.update(zip(todo, vecs, strict=True))
        return torch.stack([self._cache[t] for t in texts])

    def similarities(self, said: str, reference: str) -> tuple[float, float]:
        """(cos to the reference, max cos to a filler)."""
        e = self._embed([said, reference, *self.fillers])
        sims = e[1:] @ e[0]
        return float(sims[0]), float(sims[1:].max())

    def judge(self, said: str, reference: str) -> tuple[bool, dict[str, Any]]:
        s_ref, s_fill = self.similarities(said, reference)
        ok = s_ref >= self.min_similarity and s_ref > s_fill
        return ok, {
            "similarity": round(s_ref, 4),
            "filler_similarity": round(s_fill, 4),
            "min_similarity": self.min_similarity,
        }


#: the 1-5 content rubric of the LLM judge (written for proact)
RUBRIC = """You grade one line a robot said against what a good reply would have conveyed.
Rate how well the robot's line conveys the reference's content (1-5):
5 = the same content and intent (a paraphrase is fine);
4 = the main point of the reference, with a minor part missing or added;
3 = related to the reference's topic, but the main point is missing;
2 = a generic line that would fit almost any situation;
1 = unrelated to the reference, or contradicts it.
Judge content only, not wording, length or politeness."""

JUDGE_SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "required": ["rating", "reason"],
    "properties": {"rating": {"type": "integer", "minimum": 1, "maximum": 5}, "reason": {"type": "string"}},
}


class LLMJudge:
    """A model's 1-5 rubric rating through an LLM backend; right at ``min_rating`` or above."""

    kind = KIND_LLM

    def __init__(self, backend: Any, min_rating: int) -> None:
        if not 1 <= int(min_rating) <= 5:
            raise ConfigError(f"llm judge: min_rating must be 1-5, got {min_rating}")
        self.backend = backend
        self.min_rating = int(min_rating)
        # one loop for every call: an async client must not change loops between requests
        self._loop = asyncio.new_event_loop()
        self._seen: dict[tuple[str, str], tuple[bool, dict[str, Any]]] = {}  # one call per distinct pair

    def _request(self, said: str, reference: str) -> Any:
        from proact.cognitive.llm.base import LLMRequest

        user = json.dumps({"reference": reference, "robot_said": said}, ensure_ascii=False)
        return LLMRequest(
            messages=[{"role": "system", "content": RUBRIC}, {"role": "user", "content": user}],
            schema=JUDGE_SCHEMA,
            schema_name="dialogue_rating",
            temperature=0.0,
            max_tokens=200,
            purpose="judge",
        )

    def judge(self, said: str, reference: str) -> tuple[bool, dict[str, Any]]:
        if (said, reference) not in self._seen:
            self._seen[(said, reference)] = self._rate(said, reference)
        return self._seen[(said, reference)]

    def _rate(self, said: str, reference: str) -> tuple[bool, dict[str, Any]]:
        resp = self._loop.run_until_complete(self.backend.complete(self._request(said, reference)))
        rating = (resp.parsed or {}).get("rating") if isinstance(resp.parsed, dict) else None
        if type(rating) is not int or not 1 <= rating <= 5:
            raise ConfigError(f"llm judge: the model returned no 1-5 rating ({resp.raw_text[:120]!r})")
        return rating >= self.min_rating, {
            "rating": rating,
            "min_rating": self.min_rating,
            "prompt_tokens": resp.prompt_tokens,
        }


@functools.cache
def default_judge() -> SimilarityJudge:
    """The similarity judge with the settings of ``configs/bench/behaviour.yaml`` (loaded once)."""
    cfg = load_defaults("bench/behaviour")["dialogue"]
    return SimilarityJudge(float(cfg["min_similarity"]), list(cfg["fillers"]))
