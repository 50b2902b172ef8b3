"""The metrics: audio-motion (FGD, BeatAlign, Div_k, speed correlation) and text control
(R-precision, MM-Dist, gesture accuracy, the text-only probe, BERTScore by re-captioning)."""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import numpy as np

from proact._lazy import require
from proact.cognitive.llm.openai_backend import OpenAIBackend
from proact.data.annotate import skeleton_frames_jpeg
from proact.errors import ConfigError, DataError
from proact.eval.metrics import (
    beat_align,
    div_k_temporal,
    div_kinetic,
    frechet_distance_features,
    motion_beats,
    speed_correlation,
)
from proact.eval.motion.corpus import Corpus
from proact.eval.recaption import Recaptioner, bertscore_f1
from proact.motion.skeleton import upper_body_indices

ONSET_DIM = 52  # onset strength in the 181-d feature layout (proact.audio.layout.FEATURE_SLICES)
FEATURE_SR, FEATURE_HOP = 15360, 512  # the features' internal rate: 15360 / 512 = 30 frames/s


def onset_times(features: np.ndarray) -> np.ndarray:
    """Audio beat times (s) of one stream's features ``(T, 181)``: librosa onsets picked on
    its onset-strength envelope (dimension 52)."""

    librosa = require("librosa", "BeatAlign audio onsets")
    f = np.asarray(features, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] <= ONSET_DIM:
        raise DataError(None, f"audio features must be (T, 181), got {f.shape}")
    # float32 on purpose: librosa's numba peak picker segfaults on float64 envelopes here
    # (librosa 0.11 / numba 0.68); onset_detect(y=...) only ever hands it float32
    env = np.ascontiguousarray(np.clip(f[:, ONSET_DIM], 0.0, None), dtype=np.float32)
    if not np.any(env > 0):
        return np.zeros(0)
    return np.asarray(librosa.onset.onset_detect(onset_envelope=env, sr=FEATURE_SR, hop_length=FEATURE_HOP,
                                                 units="time"), dtype=np.float64)


def derangement(n: int) -> np.ndarray:
    """Index of the "wrong" audio for each clip: (i + n // 2) mod n (no clip keeps its own)."""
    if n < 2:
        raise DataError(None, "wrong-audio pairs need at least 2 test clips")
    return (np.arange(n) + max(1, n // 2)) % n


def _nanmean(x: list[float]) -> float:
    a = np.asarray(x, dtype=np.float64)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else float("nan")



class AudioScorer:
    """Audio-motion metrics of motion sets against the test corpus."""

    def __init__(self, corpus: Corpus, fgd_model: Any, cfg: dict) -> None:
        self.c, self.ae, self.cfg = corpus, fgd_model, cfg
        self.upper = upper_body_indices(corpus.fmt.skeleton) if corpus.fmt is not None else None
        self.audio_beats = [onset_times(a) for a in corpus.audio_agent]
        self.stresses = [np.asarray(c.get("meta", {}).get("stresses_agent"), np.float64)
                         if isinstance(c.get("meta"), dict) and c["meta"].get("stresses_agent") is not None else None
                         for c in corpus.clips]
        self.wrong = derangement(corpus.n)
        self._gt_pos: np.ndarray | None = None
        self._gt_feat: np.ndarray | None = None

    def positions(self, motion: np.ndarray) -> np.ndarray | None:
        if self.c.fmt is None:
            return None
        return np.asarray(self.c.fmt.positions(np.asarray(motion, np.float64)))

    def gt_positions(self) -> np.ndarray | None:
        if self._gt_pos is None:
            self._gt_pos = self.positions(self.c.motion)
        return self._gt_pos

    def features(self, motion: np.ndarray) -> np.ndarray:
        import torch

        from proact.eval.feature_extractor import windows

        norm = (motion - self.ae.norm["motion_mean"]) / self.ae.norm["motion_std"]
        w = windows(norm.astype(np.float32), self.ae.net.cfg.window, hop=int(self.cfg["fgd_hop"]))
        with torch.no_grad():
            return np.concatenate([self.ae.net.encode(torch.from_numpy(w[i:i + 256])).numpy()
                                   for i in range(0, len(w), 256)])

    def fgd(self, motion: np.ndarray) -> float:
        if self.ae is None:
            return float("nan")
        if self._gt_feat is None:
            self._gt_feat = self.features(self.c.motion[:, : motion.shape[1]])
        return frechet_distance_features(self.features(motion), self._gt_feat)

    def beat_scores(self, motion: np.ndarray, wrong: bool = False) -> dict[str, Any]:
        pos = self.positions(motion)
        gt = self.gt_positions()
        if pos is None or gt is None:
            return {}
        m_side, a_side, stress, corr, no_beats = [], [], [], [], 0
        for i in range(len(pos)):
            mb = motion_beats(pos[i], joints=self.upper)
            j = int(self.wrong[i]) if wrong else i
            corr.append(speed_correlation(pos[i], gt[j], joints=self.upper))
            t_end = pos.shape[1] / 30.0
            ab = self.audio_beats[j]
            ab = ab[ab < t_end]
            no_beats += int(mb.size == 0)
            m_side.append(beat_align(mb, ab, sigma=float(self.cfg["sigma"]), side=str(self.cfg["side"])))
            a_side.append(beat_align(mb, ab, sigma=float(self.cfg["sigma"]), side="audio"))
            sj = self.stresses[j]
            if sj is not None:
                st = sj[sj < t_end]
                stress.append(beat_align(mb, st, sigma=float(self.cfg["sigma"]), side=str(self.cfg["side"])))
        return {"beat_align": _nanmean(m_side), "beat_align_audio_side": _nanmean(a_side),
                "beat_align_stress": _nanmean(stress) if stress else float("nan"),
                "speed_corr": _nanmean(corr),
                "clips_without_motion_beats": no_beats, "per_clip_beat_align": [float(x) for x in m_side]}

    def score(self, motion: np.ndarray, wrong: bool = False, is_gt: bool = False) -> dict[str, Any]:
        out = self.beat_scores(motion, wrong)
        if wrong:  # same motion as its source row: only the audio pairing changed
            return out
        out["fgd"] = 0.0 if is_gt and self.ae is not None else self.fgd(motion)
        out["div_k"] = div_k_temporal(motion)
        pos = self.positions(motion)
        gt = self.gt_positions()
        out["div_kinetic"] = (div_kinetic(list(pos), reference=list(gt[:, : pos.shape[1]]))
                             if pos is not None and gt is not None else float("nan"))
        return out


class TextScorer:
    """Retrieval-model metrics (R-precision, MM-Dist, gesture accuracy) of generated motion."""

    def __init__(self, corpus: Corpus, retrieval: Any, all_captions: list[tuple[str, str]]) -> None:
        from proact.motion.text import build_text_encoder

        self.c, self.r = corpus, retrieval
        te = dict(retrieval.config.get("text_encoder") or {"name": "minilm"})
        te.pop("_target_", None)
        self.text_encoder = build_text_encoder(**te)
        caps = sorted({c for c, lab in all_captions if lab})
        self.proto_captions = caps
        self.proto_labels = [dict(all_captions)[c] for c in caps]
        self.proto_emb = self.embed_text(caps) if caps else None

    def embed_text(self, texts: list[str]) -> np.ndarray:
        import torch

        with torch.no_grad():
            feats, mask = self.text_encoder.encode(list(texts))
            return self.r.net.encode_text(feats, mask).numpy()

    def embed_motion(self, motion: np.ndarray) -> np.ndarray:
        import torch

        norm = ((motion - self.r.norm["motion_mean"]) / self.r.norm["motion_std"]).astype(np.float32)
        with torch.no_grad():
            return np.concatenate([self.r.net.encode_motion(torch.from_numpy(norm[i:i + 64])).numpy()
                                   for i in range(0, len(norm), 64)])

    def score(self, motion: np.ndarray, captions: list[str], labels: list[str], seed: int) -> dict[str, Any]:
        from proact.eval.retrieval import gesture_accuracy, r_precision

        m = self.embed_motion(motion)
        t = self.embed_text(captions)
        out: dict[str, Any] = dict(r_precision(m, t, batch=32, seed=seed))
        if self.proto_emb is not None and all(labels):
            acc, pred = gesture_accuracy(m, labels, self.proto_emb, self.proto_labels)
            out["gesture_acc"] = acc
            out["predicted_labels"] = pred
        return out


def recaption_bertscore(cfg: dict, out: Path, fmt: Any, motions: dict[str, np.ndarray],
                        intents: list[str]) -> dict[str, Any]:
    """BERTScore F1 of VLM re-captions of each system's motion against the intention text."""

    if fmt is None:
        raise ConfigError("re-captioning renders skeletons; the text corpus' motion format has none")
    backend = OpenAIBackend(model=str(cfg["recaption.model"]), base_url=str(cfg["recaption.base_url"]),
                            api_key_env=str(cfg["recaption.api_key_env"]))
    rc = Recaptioner(backend, out / "recaption_cache.jsonl", concurrency=int(cfg["recaption.concurrency"]))
    parents = list(fmt.skeleton.parents)
    frames = {name: [skeleton_frames_jpeg(p, parents, n_frames=int(cfg["recaption.n_frames"]))
                     for p in np.asarray(fmt.positions(np.asarray(motion, np.float64)))]
              for name, motion in motions.items()}

    async def caption_everything() -> list[list[str]]:
        # one event loop for every request: the recaptioner's semaphore and the backend's
        # HTTP client belong to the loop they were first used in
        return list(await asyncio.gather(*(rc.caption_all(f) for f in frames.values())))

    res: dict[str, Any] = {}
    for name, caps in zip(frames, asyncio.run(caption_everything()), strict=True):
        f1 = bertscore_f1(caps, list(intents), model=str(cfg["bertscore_model"]),
                          num_layers=cfg["bertscore_layers"])
        res[name] = {"bertscore": float(np.mean(f1)), "captions": caps}
    res["_usage"] = {"calls": rc.calls, "prompt_tokens": rc.prompt_tokens, "completion_tokens": rc.completion_tokens,
                     "model": cfg["recaption.model"], "bertscore_model": cfg["bertscore_model"]}
    return res


# ----------------------------------------------------------------------------- the run

def text_probe(tc: Corpus, text_gens: dict, tscorer: Any, intents: list[str], labels: list[str]) -> dict | None:
    """The text encoder's own ceiling on the intentions used: a linear probe on pooled features
    of the train split's captions (see :func:`proact.eval.retrieval.text_probe_accuracy`)."""
    from proact.eval.retrieval import text_probe_accuracy

    encoder = next((g.text_encoder for g in text_gens.values() if getattr(g, "text_encoder", None) is not None),
                   getattr(tscorer, "text_encoder", None))
    pairs = sorted({(k, c.get("label", "")) for c in tc.manifest["clips"] if c["split"] == "train"
                    for k in c.get("captions") or [] if c.get("label")})
    if encoder is None or not pairs or not intents or not all(labels):
        return None
    r = text_probe_accuracy(encoder, [p[0] for p in pairs], [p[1] for p in pairs], intents, labels)
    return {"encoder": getattr(encoder, "name", type(encoder).__name__), **r}
