"""The metrics: audio-motion (FGD, BeatAlign, Div_k, speed correlation) and text control
(R-precision, MM-Dist, gesture accuracy, the text-only probe, BERTScore by re-captioning)."""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import numpy as np

from proact.cognitive.llm.openai_backend import OpenAIBackend
from proact.core.constants import FPS
from proact.data.annotate import skeleton_frames_jpeg
from proact.data.clips import ClipDataset
from proact.errors import ConfigError, DataError, MotionError
from proact.eval.metrics import (
    T2M_BATCH,
    beat_align,
    div_k_temporal,
    div_kinetic,
    fgd_trust,
    frechet_distance_features,
    motion_beats,
    motion_energy,
    r_precision_t2m,
    speed_correlation,
)
from proact.eval.motion.beats import (
    BeatClip,
    BeatScorer,
    ClipBeats,
    check_clip,
    onset_beats,
    training_mean_speed,
)
from proact.eval.motion.corpus import Corpus
from proact.eval.recaption import Recaptioner, bertscore_f1
from proact.motion.skeleton import upper_body_indices

ONSET_DIM = 52  # onset strength in the 181-d feature layout (proact.audio.layout.FEATURE_SLICES)


def onset_env(features: np.ndarray, clip: str = "?") -> np.ndarray:
    """The onset-strength envelope ``(T,)`` of one stream's features ``(T, 181)``."""
    f = np.asarray(features, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] <= ONSET_DIM:
        raise DataError(f"clip {clip}", f"audio features must be (T, 181), got {f.shape}")
    return f[:, ONSET_DIM]


def onset_times(features: np.ndarray) -> np.ndarray:
    """Audio beat times (s) of one stream's features ``(T, 181)``: librosa onsets picked on
    its onset-strength envelope (dimension 52)."""
    return onset_beats(onset_env(features))


def derangement(n: int) -> np.ndarray:
    """Index of the "wrong" audio for each clip: (i + n // 2) mod n (no clip keeps its own)."""
    if n < 2:
        raise DataError(None, "wrong-audio pairs need at least 2 test clips")
    return (np.arange(n) + max(1, n // 2)) % n


def _nanmean(x: list[float]) -> float:
    a = np.asarray(x, dtype=np.float64)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else float("nan")


def train_positions(corpus: Corpus, fmt: Any) -> list[np.ndarray]:
    """Joint positions of the corpus' train split (EMAGE BC's training mean speed)."""
    try:
        ds = ClipDataset(corpus.root, "train")
    except DataError:
        return []
    return [np.asarray(fmt.positions(np.asarray(m, np.float64))) for m in ds.motion]


class AudioScorer:
    """Audio-motion metrics of motion sets against the test corpus.

    Every clip is scored: a clip without motion (or audio) beats scores 0 under every
    BeatAlign variant and is counted (``clips_without_motion_beats_<variant>``,
    ``clips_without_audio_beats``); bad clips raise typed errors naming the clip.
    """

    def __init__(self, corpus: Corpus, fgd_model: Any, cfg: dict) -> None:
        self.c, self.ae, self.cfg = corpus, fgd_model, cfg
        self.variants = [str(v) for v in cfg["beat_variants"]]
        self.upper = upper_body_indices(corpus.fmt.skeleton) if corpus.fmt is not None else None
        self.env = [onset_env(a, c["id"]) for a, c in zip(corpus.audio_agent, corpus.clips, strict=True)]
        self.audio_beats = [onset_beats(e) for e in self.env]
        self.stresses = [
            np.asarray(c.get("meta", {}).get("stresses_agent"), np.float64)
            if isinstance(c.get("meta"), dict) and c["meta"].get("stresses_agent") is not None
            else None
            for c in corpus.clips
        ]
        self.wrong = derangement(corpus.n)
        self._gt_pos: np.ndarray | None = None
        self._gt_feat: np.ndarray | None = None
        mean_speed = None
        if corpus.fmt is not None and "emage_bc" in self.variants:
            tp = train_positions(corpus, corpus.fmt)
            pos = tp or self.gt_positions()
            if pos is None:  # positions() is None only without corpus.fmt, which this branch has
                raise MotionError(None, "no joint positions to take the training mean speed from")
            mean_speed = training_mean_speed(list(pos), FPS)
            self.mean_speed_source = "train split" if tp else "test split (the corpus has no train split)"
        self.beats = BeatScorer(self.upper, mean_speed, sigma=float(cfg["sigma"]), side=str(cfg["side"]))
        self.max_extra_audio = int(cfg["window"]) - int(cfg["overlap"])

    def positions(self, motion: np.ndarray) -> np.ndarray | None:
        if self.c.fmt is None:
            return None
        m = np.asarray(motion, np.float64)
        bad = ~np.isfinite(m).all(axis=tuple(range(1, m.ndim)))
        if bad.any():
            i = int(np.argmax(bad))
            raise MotionError(f"clip {self.c.clips[i]['id']}", "motion contains NaN or Inf")
        return np.asarray(self.c.fmt.positions(m))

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
            return np.concatenate(
                [self.ae.net.encode(torch.from_numpy(w[i : i + 256])).numpy() for i in range(0, len(w), 256)]
            )

    def fgd(self, motion: np.ndarray) -> float:
        return self.fgd_with_trust(motion)[0]

    def fgd_with_trust(self, motion: np.ndarray) -> tuple[float, dict[str, Any]]:
        """FGD against the GT test windows, and :func:`fgd_trust` (N windows, latent dim)."""
        if self.ae is None:
            return float("nan"), {}
        if self._gt_feat is None:
            self._gt_feat = self.features(self.c.motion[:, : motion.shape[1]])
        f = self.features(motion)
        return frechet_distance_features(f, self._gt_feat), fgd_trust(len(f), len(self._gt_feat), f.shape[1])

    def clip_beats(self, pos: np.ndarray, i: int, j: int) -> dict[str, ClipBeats]:
        """Every variant's score of motion clip ``i`` against the audio of clip ``j``."""
        cid = str(self.c.clips[j]["id"])
        bc = BeatClip(
            cid if i == j else f"{self.c.clips[i]['id']} (audio of {cid})", pos, self.env[j], float(FPS)
        )
        check_clip(bc, self.max_extra_audio)
        bc = BeatClip(cid, pos, self.env[j], float(FPS))  # audio beats cached per audio clip
        return {v: self.beats.score(bc, v) for v in self.variants}

    def beat_scores(self, motion: np.ndarray, wrong: bool = False) -> dict[str, Any]:
        pos = self.positions(motion)
        gt = self.gt_positions()
        if pos is None or gt is None:
            return {}
        per: dict[str, list[float]] = {v: [] for v in self.variants}
        no_mb = {v: 0 for v in self.variants}
        a_side, stress, corr, no_ab = [], [], [], 0
        sigma, side = float(self.cfg["sigma"]), str(self.cfg["side"])
        for i in range(len(pos)):
            j = int(self.wrong[i]) if wrong else i
            cb = self.clip_beats(pos[i], i, j)
            for v, r in cb.items():
                per[v].append(r.score)
                no_mb[v] += int(r.n_motion_beats == 0)
            no_ab += int(self.audio_beats[j].size == 0)
            c = speed_correlation(pos[i], gt[j], joints=self.upper)
            corr.append(c if np.isfinite(c) else 0.0)  # a still clip follows no audio: 0, not dropped
            t_end = pos.shape[1] / FPS
            mb = motion_beats(pos[i], joints=self.upper)
            ab = self.audio_beats[j][self.audio_beats[j] < t_end]
            a_side.append(beat_align(mb, ab, sigma=sigma, side="audio") if ab.size else 0.0)
            sj = self.stresses[j]
            if sj is not None:
                ba = beat_align(mb, sj[sj < t_end], sigma=sigma, side=side)
                stress.append(0.0 if not np.isfinite(ba) else ba)  # no motion beats: 0, counted above
        out: dict[str, Any] = {f"beat_align_{v}": float(np.mean(per[v])) for v in self.variants}
        out |= {f"clips_without_motion_beats_{v}": no_mb[v] for v in self.variants}
        head = self.variants[0]
        out |= {
            "beat_align": out[f"beat_align_{head}"],
            "beat_align_variant": head,
            "clips_without_motion_beats": no_mb[head],
            "clips_without_audio_beats": no_ab,
            "beat_align_audio_side": float(np.mean(a_side)),
            "beat_align_stress": float(np.mean(stress)) if stress else float("nan"),
            "speed_corr": _nanmean(corr),
            "clips_scored": len(pos),
            "per_clip": {
                **{f"beat_align_{v}": per[v] for v in self.variants},
                "speed_corr": corr,
                # paired only when every clip has its stresses (one score per test clip)
                **({"beat_align_stress": stress} if len(stress) == len(pos) else {}),
            },
        }
        out["per_clip_beat_align"] = per[head]
        return out

    def score(self, motion: np.ndarray, wrong: bool = False, is_gt: bool = False) -> dict[str, Any]:
        out = self.beat_scores(motion, wrong)
        if wrong:  # same motion as its source row: only the audio pairing changed
            return out
        fgd, trust = self.fgd_with_trust(motion)
        out["fgd"] = 0.0 if is_gt and self.ae is not None else fgd
        out["fgd_trust"] = trust
        out["div_k"] = div_k_temporal(motion)
        pos = self.positions(motion)
        gt = self.gt_positions()
        for v in ("proact", "bailando"):
            key = "div_kinetic" if v == "proact" else "div_kinetic_bailando"
            out[key] = (
                div_kinetic(list(pos), reference=list(gt[:, : pos.shape[1]]), variant=v)
                if pos is not None and gt is not None
                else float("nan")
            )
        return out


class TextScorer:
    """Retrieval-model metrics (R-precision, MM-Dist, gesture accuracy) of generated motion."""

    def __init__(
        self, corpus: Corpus, retrieval: Any, all_captions: list[tuple[str, str]], protocol: str = "t2m"
    ) -> None:
        from proact.motion.text import build_text_encoder

        self.c, self.r, self.protocol = corpus, retrieval, protocol
        te = dict(retrieval.config.get("text_encoder") or {"name": "minilm"})
        te.pop("_target_", None)
        self.text_encoder = build_text_encoder(**te)
        caps = sorted({c for c, lab in all_captions if lab})
        self.proto_captions = caps
        self.proto_labels = [dict(all_captions)[c] for c in caps]
        self.proto_emb = self.embed_text(caps) if caps else None
        self._gt_energy: dict[int, tuple[float, float]] = {}

    def energy_ratios(self, motion: np.ndarray) -> dict[str, float]:
        """Mean joint speed and acceleration of ``motion`` over the GT clips' of the same length
        (:func:`proact.eval.metrics.motion_energy`); {} for a format without joint positions."""
        if self.c.fmt is None:
            return {}
        n = int(motion.shape[1])
        if n not in self._gt_energy:
            self._gt_energy[n] = motion_energy(self.c.fmt.positions(self.c.motion[:, :n].astype(np.float64)))
        speed, accel = motion_energy(self.c.fmt.positions(np.asarray(motion, np.float64)))
        gt_speed, gt_accel = self._gt_energy[n]
        return {"speed_ratio": speed / gt_speed, "accel_ratio": accel / gt_accel}

    def embed_text(self, texts: list[str]) -> np.ndarray:
        import torch

        with torch.no_grad():
            feats, mask = self.text_encoder.encode(list(texts))
            return self.r.net.encode_text(feats, mask).numpy()

    def embed_motion(self, motion: np.ndarray) -> np.ndarray:
        import torch

        norm = ((motion - self.r.norm["motion_mean"]) / self.r.norm["motion_std"]).astype(np.float32)
        with torch.no_grad():
            return np.concatenate(
                [
                    self.r.net.encode_motion(torch.from_numpy(norm[i : i + 64])).numpy()
                    for i in range(0, len(norm), 64)
                ]
            )

    def score(self, motion: np.ndarray, captions: list[str], labels: list[str], seed: int) -> dict[str, Any]:
        from proact.eval.retrieval import gesture_accuracy

        m = self.embed_motion(motion)
        t = self.embed_text(captions)
        out: dict[str, Any] = self.r_precision(m, t, seed) | self.energy_ratios(motion)
        if self.proto_emb is not None and all(labels):
            acc, pred = gesture_accuracy(m, labels, self.proto_emb, self.proto_labels)
            out["gesture_acc"] = acc
            out["predicted_labels"] = pred
        return out

    def r_precision(self, m: np.ndarray, t: np.ndarray, seed: int) -> dict[str, Any]:
        """R@1-3 and MM-Dist: the T2M protocol when asked and N >= 32, else proact's former one,
        labelled "not the T2M protocol"."""
        from proact.eval.retrieval import r_precision

        if self.protocol == "t2m" and len(m) >= T2M_BATCH:
            return {**r_precision_t2m(m, t, seed=seed), "protocol": "t2m"}
        why = (
            f"not the T2M protocol: {len(m)} pairs < {T2M_BATCH}, motions rank texts, partial batch kept"
            if self.protocol == "t2m"
            else "proact: motions rank texts, partial batch kept (not the T2M protocol)"
        )
        return {**r_precision(m, t, batch=T2M_BATCH, seed=seed), "protocol": why}


def recaption_bertscore(
    cfg: dict, out: Path, fmt: Any, motions: dict[str, np.ndarray], intents: list[str]
) -> dict[str, Any]:
    """BERTScore F1 of VLM re-captions of each system's motion against the intention text."""

    if fmt is None:
        raise ConfigError("re-captioning renders skeletons; the text corpus' motion format has none")
    backend = OpenAIBackend(
        model=str(cfg["recaption.model"]),
        base_url=str(cfg["recaption.base_url"]),
        api_key_env=str(cfg["recaption.api_key_env"]),
    )
    rc = Recaptioner(backend, out / "recaption_cache.jsonl", concurrency=int(cfg["recaption.concurrency"]))
    parents = list(fmt.skeleton.parents)
    frames = {
        name: [
            skeleton_frames_jpeg(p, parents, n_frames=int(cfg["recaption.n_frames"]))
            for p in np.asarray(fmt.positions(np.asarray(motion, np.float64)))
        ]
        for name, motion in motions.items()
    }

    async def caption_everything() -> list[list[str]]:
        # one event loop for every request: the recaptioner's semaphore and the backend's
        # HTTP client belong to the loop they were first used in
        return list(await asyncio.gather(*(rc.caption_all(f) for f in frames.values())))

    res: dict[str, Any] = {}
    for name, caps in zip(frames, asyncio.run(caption_everything()), strict=True):
        f1 = bertscore_f1(
            caps, list(intents), model=str(cfg["bertscore_model"]), num_layers=cfg["bertscore_layers"]
        )
        res[name] = {"bertscore": float(np.mean(f1)), "captions": caps}
    res["_usage"] = {
        "calls": rc.calls,
        "prompt_tokens": rc.prompt_tokens,
        "completion_tokens": rc.completion_tokens,
        "model": cfg["recaption.model"],
        "bertscore_model": cfg["bertscore_model"],
    }
    return res


# ----------------------------------------------------------------------------- the run


def text_probe(
    tc: Corpus, text_gens: dict, tscorer: Any, intents: list[str], labels: list[str]
) -> dict | None:
    """The text encoder's own ceiling on the intentions used: a linear probe on pooled features
    of the train split's captions (see :func:`proact.eval.retrieval.text_probe_accuracy`)."""
    from proact.eval.retrieval import text_probe_accuracy

    encoder = next(
        (g.text_encoder for g in text_gens.values() if getattr(g, "text_encoder", None) is not None),
        getattr(tscorer, "text_encoder", None),
    )
    pairs = sorted(
        {
            (k, c.get("label", ""))
            for c in tc.manifest["clips"]
            if c["split"] == "train"
            for k in c.get("captions") or []
            if c.get("label")
        }
    )
    if encoder is None or not pairs or not intents or not all(labels):
        return None
    r = text_probe_accuracy(encoder, [p[0] for p in pairs], [p[1] for p in pairs], intents, labels)
    return {"encoder": getattr(encoder, "name", type(encoder).__name__), **r}
