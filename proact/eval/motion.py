"""``python -m proact.eval motion``: the paper's Table 2 protocol on any corpus the library loads.

Usage::

    python -m proact.eval motion ckpt=<backbone model.pt> [controlnet=...] [joint=...] [diffusion=...] \\
        fgd_ae=<model.pt> retrieval=<model.pt> data=<audio-motion corpus> text_data=<text-motion corpus> \\
        seeds=3 steps=50 max_clips=0 out=outputs/eval_motion \\
        [recaption.base_url=http://... recaption.model=...] [bertscore_model=minilm]

Protocol (every choice is recorded in ``results.json``):

- Sampling: every test clip is generated through :class:`~proact.motion.streaming.StreamingGenerator`
  with the runtime's chunking (window 60, overlap 30: 30 new frames per chunk after 30 cached
  ones), fed both audio streams of the clip. Each (seed, clip) pair gets its own noise
  stream (``seed * 100003 + clip index``), so seeds are independent repetitions.
- Systems: GT; the backbone; the ControlNet (with no intention its branch is skipped, so its
  audio metrics are the backbone's by construction -- checked on one clip and recomputed
  only if the check fails); the joint-training baseline (no intention on audio data); the
  DDIM baseline; a mean-pose baseline (the train-split mean vector held still); "wrong
  audio" rows: GT and backbone motion scored against another test clip's audio (a fixed
  derangement: clip i against clip (i + N/2) mod N).
- FGD: the FGD autoencoder's latent of every 60-frame window (hop 30) of the normalised
  motion (the autoencoder's own normalisation stats), generated vs GT test windows. GT's own
  FGD is 0 by definition; ``fgd_gt_train`` (GT train vs GT test) is reported as the floor a
  perfect model could reach on this split.
- BeatAlign (default): FACT/AIST++ side, averaged over motion beats, sigma 0.1 s (see
  :mod:`proact.eval.metrics`); motion beats = upper-body speed minima; audio beats = onsets
  of the agent (speaking) stream picked by ``librosa.onset.onset_detect`` on the stream's
  onset-strength feature (dimension 52 of 181, 30 frames/s = 15360 Hz / hop 512, the rate
  it was computed at), which is what ``onset_detect(y=wave)`` does on the same envelope.
  Per clip, then averaged over clips; a clip without motion beats has no score (counted).
  Extra: the audio-side variant (Bailando/EMAGE averaging), defined for still motion too
  (0), and, where the corpus stores them (synthdyad), BeatAlign against the ground-truth
  stressed-syllable onsets.
- Div_k: audio2photoreal's temporal variance of the raw motion vector (the paper's Div_k);
  Div_kin: Bailando's kinetic-feature diversity (z-normalised with GT), a named extra.
- Text (held-out paraphrases): each text test clip's intention is one of its captions (the
  test split holds the held-out paraphrase set; the fraction never seen in the train split
  is reported), set at chunk 0, with N(0, 1) noise audio in normalised units as in the
  ControlNet's training. R-precision top-1/2/3 (batches of 32) and MM-Dist of the retrieval
  model; gesture accuracy = the retrieval model's nearest label (label prototypes from
  every caption of the corpus). BERTScore only by re-captioning with a configured
  vision-language backend; otherwise the column says it was not measured.
"""

from __future__ import annotations

import asyncio
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from proact.errors import CheckpointError, ConfigError, DataError

DEFAULTS: dict[str, Any] = {
    "ckpt": None,
    "controlnet": None,
    "joint": None,
    "diffusion": None,
    "fgd_ae": None,
    "retrieval": None,
    "data": None,
    "text_data": None,
    "seeds": 3,
    "steps": 50,
    "ddim_steps": 200,
    "window": 60,
    "overlap": 30,
    "max_clips": 0,
    "max_text_clips": 0,
    "out": "outputs/eval_motion",
    "sigma": 0.1,
    "side": "motion",
    "fgd_hop": 30,
    "threads": 1,
    "progress": True,
    "n_samples": 3,
    "text_backbone": True,
    # classifier-free guidance of the ControlNet on its intention (needs a ControlNet trained
    # with caption dropout) and the flow time from which steps run unguided: a value != 1 adds
    # the text-control row "Ours (ControlNet, guided)" beside the unguided one
    "guidance": 1.0,
    "guidance_until": 1.0,
    "recaption.base_url": None,
    "recaption.model": None,
    "recaption.api_key_env": "OPENAI_API_KEY",
    "recaption.n_frames": 6,
    "recaption.concurrency": 4,
    "bertscore_model": "minilm",
    "bertscore_layers": None,
    "plot": True,
}

ONSET_DIM = 52  # onset strength in the 181-d feature layout (proact.audio.features.FEATURE_SLICES)
FEATURE_SR, FEATURE_HOP = 15360, 512  # the features' internal rate: 15360 / 512 = 30 frames/s
NOT_MEASURED_VLM = "not measured: no VLM configured"

# table order and the paper's names
SYSTEM_LABELS = {
    "gt": "GT",
    "backbone": "Ours (backbone, audio only)",
    "controlnet": "Ours (ControlNet)",
    "controlnet_guided": "Ours (ControlNet, guided)",
    "joint": "Ours (Joint-Training)",
    "diffusion": "DDIM baseline",
    "mean_pose": "Mean pose",
    "gt_wrong_audio": "GT, wrong audio",
    "backbone_wrong_audio": "Backbone, wrong audio",
}
AUDIO_METRICS = ("fgd", "beat_align", "beat_align_audio_side", "beat_align_stress", "speed_corr", "div_k",
                 "div_kinetic")
TEXT_METRICS = ("top1", "top2", "top3", "mm_dist", "gesture_acc", "bertscore")


# ----------------------------------------------------------------------------- small pieces

def onset_times(features: np.ndarray) -> np.ndarray:
    """Audio beat times (s) of one stream's features ``(T, 181)``: librosa onsets picked on
    its onset-strength envelope (dimension 52)."""
    from proact._lazy import require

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


def _mean_std(values: list[float]) -> dict[str, Any]:
    v = [float(x) for x in values]
    finite = [x for x in v if math.isfinite(x)]
    if not finite:
        return {"per_seed": v, "mean": None, "std": None, "n": 0}
    std = float(np.std(finite, ddof=1)) if len(finite) > 1 else 0.0
    return {"per_seed": v, "mean": float(np.mean(finite)), "std": std, "n": len(finite)}


def _nanmean(x: list[float]) -> float:
    a = np.asarray(x, dtype=np.float64)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else float("nan")


@dataclass
class Corpus:
    """The test split of one corpus, plus what the metrics need from it."""

    root: Path
    manifest: dict
    motion: np.ndarray  # (N, T, D) raw
    audio_agent: np.ndarray  # (N, T, 181) raw
    audio_user: np.ndarray
    clips: list[dict]
    stats: dict
    fmt: Any  # MotionFormat or None (parameter formats without a skeleton)

    @property
    def n(self) -> int:
        return len(self.clips)


def load_corpus(root: Any, role: str, max_clips: int = 0) -> Corpus:
    from proact.data.clips import ClipDataset, load_stats
    from proact.inference import motion_format_from_dict

    if root is None:
        raise ConfigError(f"{role}= is required (a corpus folder with manifest.json)")
    ds = ClipDataset(root, "test")
    if len(ds) == 0:
        raise DataError(Path(root) / "manifest.json", f"{role}: the corpus has no test clips")
    n = len(ds) if not max_clips else min(len(ds), int(max_clips))
    try:
        fmt = motion_format_from_dict(ds.motion_format)
    except Exception as exc:  # noqa: BLE001 - any parse failure is a corpus problem
        raise DataError(Path(root) / "manifest.json", f"{role}: unreadable motion_format ({exc})") from None
    return Corpus(Path(root), ds.manifest, ds.motion[:n], ds.audio_agent[:n], ds.audio_user[:n], ds.clips[:n],
                  load_stats(root), fmt)


def _load_eval_model(path: Any, stage: str, corpus: Corpus, role: str):
    from proact.training.checkpoint import load_model

    if path is None:
        return None
    if not Path(path).exists():
        raise CheckpointError(f"{path}: {role} checkpoint file does not exist")
    m = load_model(path, expect_stage=stage, expect_motion_format=corpus.manifest["motion_format"])
    norm = {k: np.asarray(m.stats[k].numpy() if hasattr(m.stats[k], "numpy") else m.stats[k], np.float32)
            for k in ("motion_mean", "motion_std")} if m.stats else \
        {"motion_mean": corpus.stats["motion_mean"], "motion_std": corpus.stats["motion_std"]}
    m.norm = norm  # type: ignore[attr-defined]
    return m


def _load_gen(path: Any, role: str, stage: str, corpus: Corpus, cfg: dict, steps: int, guided: bool = False,
              text_encoder: Any = None):
    from proact.inference import load_generator

    if not Path(path).exists():
        raise CheckpointError(f"{path}: {role} checkpoint file does not exist")
    guide: dict[str, Any] = {"guidance": float(cfg["guidance"]), "guidance_until": float(cfg["guidance_until"])} \
        if guided else {}
    gen = load_generator(path, steps=steps, window=int(cfg["window"]), overlap=int(cfg["overlap"]),
                         expect_motion_format=corpus.manifest["motion_format"], text_encoder=text_encoder, **guide)
    if gen.stage != stage:
        raise CheckpointError(f"{path}: {role}= expects a checkpoint of stage '{stage}', this one was trained by "
                              f"stage '{gen.stage}'")
    return gen


def generate_clips(gen: Any, audio_agent: np.ndarray, audio_user: np.ndarray, seed: int,
                   intentions: Sequence[str | None] | None = None, desc: str = "", progress: bool = True) -> np.ndarray:
    """Stream every clip ``(N, T, 181) x 2`` through ``gen`` -> motion ``(N, T', D)`` raw.

    ``intentions[i]`` (or None) is set before chunk 0 of clip i.
    """
    from tqdm.auto import tqdm

    out = []
    for i in tqdm(range(len(audio_agent)), desc=desc, unit="clip", disable=not progress, leave=False):
        gen.seed = int(seed) * 100003 + i  # generate() resets the noise stream from this
        intent = {0: intentions[i]} if intentions is not None and intentions[i] else None
        out.append(gen.generate(audio_agent[i], audio_user[i], intentions=intent))
    return np.stack(out)


def noise_audio(gen: Any, n: int, t: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Raw features whose normalised value is N(0, 1): the ControlNet's training audio."""
    rng = np.random.default_rng(10_000 + int(seed))
    z = rng.standard_normal((n, t, 362)).astype(np.float32)
    raw = z * gen.stats.audio_std + gen.stats.audio_mean
    return raw[..., :181].copy(), raw[..., 181:].copy()


# ----------------------------------------------------------------------------- metrics

class AudioScorer:
    """Audio-motion metrics of motion sets against the test corpus."""

    def __init__(self, corpus: Corpus, fgd_model: Any, cfg: dict) -> None:
        from proact.motion.skeleton import upper_body_indices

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
        from proact.eval.metrics import frechet_distance_features

        if self.ae is None:
            return float("nan")
        if self._gt_feat is None:
            self._gt_feat = self.features(self.c.motion[:, : motion.shape[1]])
        return frechet_distance_features(self.features(motion), self._gt_feat)

    def beat_scores(self, motion: np.ndarray, wrong: bool = False) -> dict[str, Any]:
        from proact.eval.metrics import beat_align, motion_beats, speed_correlation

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
        from proact.eval.metrics import div_k_temporal, div_kinetic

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
    from proact.cognitive.llm.openai_backend import OpenAIBackend
    from proact.data.annotate import skeleton_frames_jpeg
    from proact.eval.recaption import Recaptioner, bertscore_f1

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

def _check_cfg(cfg: dict) -> None:
    for k in ("seeds", "steps", "ddim_steps", "window", "overlap", "fgd_hop"):
        if not isinstance(cfg[k], int) or cfg[k] < (0 if k == "overlap" else 1):
            raise ConfigError(f"{k} must be a positive integer, got {cfg[k]!r}")
    if not isinstance(cfg["max_clips"], int) or cfg["max_clips"] < 0:
        raise ConfigError(f"max_clips must be an integer >= 0 (0 = all), got {cfg['max_clips']!r}")
    if cfg["side"] not in ("motion", "audio"):
        raise ConfigError(f"side must be 'motion' or 'audio', got {cfg['side']!r}")
    if cfg["ckpt"] is None:
        raise ConfigError("ckpt= is required: the backbone model.pt to evaluate")
    if (cfg["recaption.base_url"] is None) != (cfg["recaption.model"] is None):
        raise ConfigError("re-captioning needs both recaption.base_url= and recaption.model=")


def evaluate(cfg: dict) -> dict[str, Any]:
    """Run the protocol of the module docstring; writes results.json, REPORT.md and a plot."""
    import torch
    from tqdm.auto import tqdm

    from proact.eval.speed import machine_info

    cfg = {**DEFAULTS, **cfg}
    _check_cfg(cfg)
    if cfg["threads"]:
        torch.set_num_threads(int(cfg["threads"]))
    t_start = time.perf_counter()
    out = Path(cfg["out"])
    progress = bool(cfg["progress"])
    seeds = list(range(int(cfg["seeds"])))

    corpus = load_corpus(cfg["data"], "data", int(cfg["max_clips"]))
    if corpus.n < 2:
        raise DataError(corpus.root / "manifest.json", "data: need at least 2 test clips (wrong-audio pairs)")
    gens = {"backbone": _load_gen(cfg["ckpt"], "ckpt", "backbone", corpus, cfg, int(cfg["steps"]))}
    for role, steps in (("controlnet", cfg["steps"]), ("joint", cfg["steps"]), ("diffusion", cfg["ddim_steps"])):
        if cfg[role] is not None:
            gens[role] = _load_gen(cfg[role], role, role, corpus, cfg, int(steps))
    fgd_model = _load_eval_model(cfg["fgd_ae"], "fgd_ae", corpus, "fgd_ae")
    tc, retrieval = load_text_corpus(cfg)  # checked before the (long) sampling starts
    scorer = AudioScorer(corpus, fgd_model, cfg)
    new = int(cfg["window"]) - int(cfg["overlap"])
    t_gen = (corpus.motion.shape[1] // new) * new
    notes: list[str] = []
    if corpus.fmt is None:
        notes.append(f"motion format '{corpus.manifest['motion_format'].get('name')}' has no skeleton in the library: "
                     "BeatAlign and Div_kin (joint positions) are not measured")
    systems: dict[str, dict[str, Any]] = {}
    per_seed: dict[str, list[dict[str, Any]]] = {}
    samples: dict[str, np.ndarray] = {}
    n_samp = min(int(cfg["n_samples"]), corpus.n)

    # --- deterministic rows ---------------------------------------------------------------
    gt = corpus.motion[:, :t_gen]
    mean_pose = np.broadcast_to(corpus.stats["motion_mean"], gt.shape).astype(np.float32)
    per_seed["gt"] = [scorer.score(gt, is_gt=True)]
    per_seed["gt_wrong_audio"] = [scorer.score(gt, wrong=True)]
    per_seed["mean_pose"] = [scorer.score(mean_pose)]
    samples["gt"] = gt[:n_samp]
    fgd_floor = None
    if fgd_model is not None:
        try:
            from proact.data.clips import ClipDataset

            train = ClipDataset(corpus.root, "train").motion[:, :t_gen]
        except DataError:
            train = np.zeros((0,))
        if len(train) >= corpus.n:
            # the same number of clips as the test set: a Frechet distance of few samples is
            # biased upwards, so the floor must pay the same small-sample price as the systems
            rng = np.random.default_rng(0)
            floors = [scorer.fgd(train[rng.choice(len(train), corpus.n, replace=False)]) for _ in range(5)]
            fgd_floor = {"mean": float(np.mean(floors)), "std": float(np.std(floors, ddof=1)), "n": len(floors),
                         "per_subset": floors, "clips_per_subset": corpus.n}

    # --- generated rows ---------------------------------------------------------------------
    check: dict[str, Any] = {}
    bar = tqdm(total=len(seeds) * len(gens), desc="systems x seeds", unit="run", disable=not progress)
    for s in seeds:
        motions: dict[str, np.ndarray] = {}
        for name, gen in gens.items():
            if name == "controlnet":
                # no intention: the branch is skipped and the stream is the backbone's; verify on clip 0
                one = generate_clips(gen, corpus.audio_agent[:1], corpus.audio_user[:1], s, progress=False)
                diff = float(np.abs(one - motions["backbone"][:1]).max())
                check.setdefault("controlnet_no_intention_max_abs_diff", []).append(diff)
                if diff <= 1e-5:
                    motions[name] = motions["backbone"]
                else:
                    notes.append(f"seed {s}: the ControlNet without intention differs from ckpt= by {diff:.3g} "
                                 "(another backbone?); its audio rows were generated separately")
                    motions[name] = generate_clips(gen, corpus.audio_agent, corpus.audio_user, s,
                                                   desc=f"{name} seed {s}", progress=progress)
            else:
                motions[name] = generate_clips(gen, corpus.audio_agent, corpus.audio_user, s,
                                               desc=f"{name} seed {s}", progress=progress)
            per_seed.setdefault(name, []).append(scorer.score(motions[name]))
            if s == 0:
                samples[name] = motions[name][:n_samp]
            bar.update(1)
        per_seed.setdefault("backbone_wrong_audio", []).append(scorer.score(motions["backbone"], wrong=True))
    bar.close()

    for name, rows in per_seed.items():
        systems[name] = {"label": SYSTEM_LABELS[name], "audio": {}, "text": {}, "seeds": len(rows)}
        for m in AUDIO_METRICS + ("clips_without_motion_beats",):
            if rows and m in rows[0]:
                systems[name]["audio"][m] = _mean_std([r[m] for r in rows])
    if "controlnet" in systems:
        systems["controlnet"]["audio_note"] = "no intention: identical to the backbone by construction (checked)"

    # --- text rows ----------------------------------------------------------------------------
    text_info: dict[str, Any] = {"measured": False}
    text_gens = {k: g for k, g in gens.items() if k in ("controlnet", "joint")}
    if "controlnet" in text_gens and float(cfg["guidance"]) != 1.0:
        text_gens["controlnet_guided"] = _load_gen(cfg["controlnet"], "controlnet", "controlnet", corpus, cfg,
                                                   int(cfg["steps"]), guided=True,
                                                   text_encoder=text_gens["controlnet"].text_encoder)
    if tc is None:
        text_info["reason"] = "not measured: no text_data="
    elif not text_gens:
        text_info["reason"] = "not measured: no controlnet= or joint= checkpoint"
    else:
        text_info = _text_metrics(cfg, out, tc, retrieval, gens, text_gens, seeds, systems, samples, progress, notes)

    result = {
        "format": "proact-eval-motion/1",
        "config": {k: (str(v) if isinstance(v, Path) else v) for k, v in cfg.items()},
        "machine": machine_info(),
        "corpus": {"data": str(corpus.root), "corpus": corpus.manifest.get("corpus"), "test_clips": corpus.n,
                   "frames_per_clip": t_gen, "motion_format": corpus.manifest["motion_format"].get("name")},
        "protocol": {
            "chunking": {"window": cfg["window"], "overlap": cfg["overlap"], "new_frames": new},
            "fgd": f"AE latent of 60-frame windows, hop {cfg['fgd_hop']}, generated vs GT test",
            "beat_align": f"sigma {cfg['sigma']} s, averaged over {cfg['side']} beats, upper-body speed minima vs "
                          "librosa onsets of the agent stream's onset-strength feature",
            "div_k": "audio2photoreal temporal variance of the raw motion vector (np.var over time, mean)",
            "div_kinetic": "Bailando kinetic-feature diversity, z-normalised with GT",
            "wrong_audio": "clip i scored against clip (i + N/2) mod N",
        },
        "fgd_gt_train": fgd_floor,
        "checkpoints": _checkpoint_info(cfg),
        "systems": systems,
        "text": text_info,
        "checks": check,
        "notes": notes,
        "wall_s": round(time.perf_counter() - t_start, 1),
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(_jsonable(result), indent=1))
    np.savez_compressed(out / "samples.npz", **{f"{k}": v for k, v in samples.items()},  # type: ignore[arg-type]
                        parents=np.asarray(corpus.fmt.skeleton.parents if corpus.fmt is not None else [], np.int64),
                        motion_format=json.dumps(corpus.manifest["motion_format"]))
    (out / "REPORT.md").write_text(report_markdown(result))
    if cfg["plot"]:
        plot_metrics(result, out / "metrics.png")
    return result


def caption_lists(tc: Corpus) -> list[list[str]]:
    return [list(c.get("captions") or ([c["caption"]] if c.get("caption") else [])) for c in tc.clips]


def load_text_corpus(cfg: dict) -> tuple[Corpus | None, Any]:
    """The text-motion test split (checked to carry captions) and the retrieval model."""
    if cfg["text_data"] is None:
        return None, None
    tc = load_corpus(cfg["text_data"], "text_data", int(cfg["max_text_clips"]))
    caps_per_clip = caption_lists(tc)
    if not all(caps_per_clip):
        missing = [c["id"] for c, k in zip(tc.clips, caps_per_clip, strict=True) if not k]
        raise DataError(tc.root / "manifest.json", f"text_data: test clips without captions (e.g. {missing[0]!r}); "
                        "is this an audio-motion corpus?")
    if tc.n < 2:
        raise DataError(tc.root / "manifest.json", "text_data: need at least 2 test clips")
    return tc, _load_eval_model(cfg["retrieval"], "retrieval", tc, "retrieval")


def _text_metrics(cfg: dict, out: Path, tc: Corpus, retrieval: Any, gens: dict, text_gens: dict, seeds: list[int],
                  systems: dict, samples: dict, progress: bool, notes: list[str]) -> dict[str, Any]:
    from tqdm.auto import tqdm

    labels = [c.get("label", "") for c in tc.clips]
    caps_per_clip = caption_lists(tc)
    train_caps: set[str] = set()
    all_caps: list[tuple[str, str]] = []
    for c in tc.manifest["clips"]:
        for k in c.get("captions") or []:
            all_caps.append((k, c.get("label", "")))
            if c["split"] == "train":
                train_caps.add(k)
    tscorer = TextScorer(tc, retrieval, all_caps) if retrieval is not None else None
    new = int(cfg["window"]) - int(cfg["overlap"])
    t_gen = (tc.motion.shape[1] // new) * new
    gt = tc.motion[:, :t_gen]
    used: list[str] = []
    per: dict[str, list[dict[str, Any]]] = {}
    # the audio-only backbone on the same prompts is the no-control reference (optional: it costs a system)
    gen_for_text = ({"backbone": gens["backbone"]} if cfg["text_backbone"] else {}) | text_gens
    last: dict[str, np.ndarray] = {}
    intents0: list[str] = []
    bar = tqdm(total=len(seeds) * len(gen_for_text), desc="text: systems x seeds", unit="run", disable=not progress)
    for s in seeds:
        intents = [caps[(s + i) % len(caps)] for i, caps in enumerate(caps_per_clip)]
        used += intents
        if s == 0:
            intents0 = intents
        if tscorer is not None:
            per.setdefault("gt", []).append(tscorer.score(gt, intents, labels, s))
        for name, gen in gen_for_text.items():
            na, nu = noise_audio(gen, tc.n, tc.motion.shape[1], s)
            motion = generate_clips(gen, na, nu, s, intentions=None if name == "backbone" else intents,
                                    desc=f"text {name} seed {s}", progress=progress)
            if tscorer is not None:
                per.setdefault(name, []).append(tscorer.score(motion, intents, labels, s))
            if s == 0:
                last[name] = motion
                samples[f"text_{name}"] = motion[: int(cfg["n_samples"])]
            bar.update(1)
    bar.close()
    samples["text_gt"] = gt[: int(cfg["n_samples"])]
    for name, rows in per.items():
        systems.setdefault(name, {"label": SYSTEM_LABELS[name], "audio": {}, "text": {}, "seeds": len(rows)})
        for m in ("top1", "top2", "top3", "mm_dist", "gesture_acc"):
            if rows and m in rows[0]:
                systems[name]["text"][m] = _mean_std([r[m] for r in rows])
        if rows and "predicted_labels" in rows[0]:
            systems[name]["text"]["predicted_labels_seed0"] = rows[0]["predicted_labels"]
    if "backbone" in systems:
        systems["backbone"]["text_note"] = "no intention (audio-only, noise audio): the chance-level reference"
    info: dict[str, Any] = {
        "measured": True, "text_data": str(tc.root), "test_clips": tc.n,
        "text_probe": _text_probe(tc, text_gens, tscorer, used, labels * len(seeds)),
        "retrieval": None if tscorer is None else str(cfg["retrieval"]),
        "retrieval_reason": None if tscorer is not None else "not measured: no retrieval= checkpoint",
        "held_out_caption_fraction": float(np.mean([u not in train_caps for u in used])) if used else None,
        "r_precision_batch": min(32, tc.n),
        "labels": sorted(set(labels)),
        "intentions_seed0": intents0,
        "audio": "N(0, 1) noise in normalised units (as the ControlNet's training)",
    }
    if cfg["recaption.base_url"] is not None:
        motions = {"gt": gt, **{k: v for k, v in last.items() if k != "backbone"}}
        bs = recaption_bertscore(cfg, out, tc.fmt, motions, intents0)
        for name, r in bs.items():
            if name.startswith("_"):
                continue
            systems[name]["text"]["bertscore"] = _mean_std([r["bertscore"]])
            systems[name]["text"]["recaptions_seed0"] = r["captions"]
        info["bertscore"] = {"measured": True, **bs["_usage"], "seeds": [0]}
    else:
        info["bertscore"] = {"measured": False, "reason": NOT_MEASURED_VLM}
    return info


def _text_probe(tc: Corpus, text_gens: dict, tscorer: Any, intents: list[str], labels: list[str]) -> dict | None:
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


def _checkpoint_info(cfg: dict) -> dict[str, Any]:
    """Path, stage, preset and training step of every model the run used."""
    from proact.training.checkpoint import read_export

    info = {}
    for role in ("ckpt", "controlnet", "joint", "diffusion", "fgd_ae", "retrieval"):
        if cfg[role] is not None:
            ex = read_export(cfg[role])
            info[role] = {"path": str(cfg[role]), "stage": ex["config"].get("stage"),
                          "preset": ex["config"].get("preset"), "global_step": (ex.get("meta") or {}).get("global_step")}
    return info


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    return x


# ----------------------------------------------------------------------------- report

def _fmt(ms: dict | None, digits: int = 3, empty: str = "-") -> str:
    if not ms or ms.get("mean") is None:
        return empty
    if ms.get("n", 1) > 1:
        return f"{ms['mean']:.{digits}f} ± {ms['std']:.{digits}f}"
    return f"{ms['mean']:.{digits}f}"


def report_markdown(res: dict) -> str:
    sy = res["systems"]
    order = [k for k in SYSTEM_LABELS if k in sy]
    bs_info = (res.get("text") or {}).get("bertscore") or {}
    bs_empty = "-" if bs_info.get("measured") else NOT_MEASURED_VLM
    c = res["corpus"]
    lines = [
        "# Motion evaluation (Table 2 protocol)",
        "",
        f"Corpus `{c['corpus']}` ({c['test_clips']} test clips x {c['frames_per_clip']} frames, format "
        f"`{c['motion_format']}`); {res['config']['seeds']} seed(s), {res['config']['steps']} Euler steps"
        f" (DDIM {res['config']['ddim_steps']}), streaming window {res['config']['window']} / overlap "
        f"{res['config']['overlap']}"
        + (f"; ControlNet guidance {res['config']['guidance']:g} up to flow time {res['config']['guidance_until']:g}"
           if float(res["config"].get("guidance", 1.0)) != 1.0 else "") + ". Mean ± std over seeds.",
        "",
        "Div_k is audio2photoreal's temporal variance (the paper's Div_k); Div_kin is Bailando's "
        "kinetic-feature diversity (extra). BeatAlign: " + res["protocol"]["beat_align"] + ".",
        "",
        "Speed corr.: Pearson correlation of the upper-body speed envelope with the GT clip of the same "
        "audio (wrong-audio rows: with the GT clip of the audio they are paired with); GT's own is 1 by "
        "definition.",
        "",
        "| System | FGD ↓ | BeatAlign ↑ | Div_k ↑ | BERTScore ↑ | BeatAlign (audio side) ↑ | BeatAlign vs GT stresses ↑ "
        "| Speed corr. ↑ | Div_kin ↑ |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for k in order:
        a, t = sy[k].get("audio", {}), sy[k].get("text", {})
        if not a:  # a text-only system (the guided ControlNet): its row is in the text table
            continue
        wrong = k.endswith("wrong_audio")
        ba = _fmt(a.get("beat_align"))
        if ba == "-" and a.get("clips_without_motion_beats", {}).get("mean"):
            ba = "n/a (no motion beats)"
        fgd = _fmt(a.get("fgd"), 2)
        if k == "gt":
            fgd = "0 (reference)"
        if k == "controlnet":
            fgd += " (= backbone)"
        bert = _fmt(t.get("bertscore"), 4, empty=bs_empty if k in ("gt", "controlnet", "joint") else "-")
        lines.append(f"| {sy[k]['label']} | {'-' if wrong else fgd} | {ba} | {'-' if wrong else _fmt(a.get('div_k'))} "
                     f"| {bert} | {_fmt(a.get('beat_align_audio_side'))} | {_fmt(a.get('beat_align_stress'))} "
                     f"| {_fmt(a.get('speed_corr'))} | {'-' if wrong else _fmt(a.get('div_kinetic'))} |")
    if res.get("fgd_gt_train") is not None:
        fl = res["fgd_gt_train"]
        lines += ["", f"FGD floor (GT train clips vs GT test clips, same extractor, {fl['n']} random subsets of "
                  f"{fl['clips_per_subset']} train clips): {fl['mean']:.2f} ± {fl['std']:.2f}."]
    tx = res.get("text") or {}
    lines += ["", "## Text control (held-out paraphrased captions, retrieval model)", ""]
    if not tx.get("measured"):
        lines.append(tx.get("reason", "not measured"))
    elif tx.get("retrieval") is None:
        lines.append(tx.get("retrieval_reason", "not measured"))
    else:
        lines += [
            f"{tx['test_clips']} test clips of `{tx['text_data']}`; held-out caption fraction "
            f"{tx['held_out_caption_fraction']:.2f}; {tx['audio']}; R-precision in batches of "
            f"{tx.get('r_precision_batch')} (chance R@1 = {1 / max(1, tx.get('r_precision_batch') or 1):.3f}); "
            f"{len(tx['labels'])} gesture labels (chance accuracy {1 / max(1, len(tx['labels'])):.3f}).",
            "",
            "| System | R@1 ↑ | R@2 ↑ | R@3 ↑ | MM-Dist ↓ | Gesture accuracy ↑ |",
            "|---|---|---|---|---|---|",
        ]
        for k in order:
            t = sy[k].get("text", {})
            if "top1" not in t:
                continue
            label = sy[k]["label"] + (" (no intention)" if k == "backbone" else "")
            lines.append(f"| {label} | {_fmt(t.get('top1'))} | {_fmt(t.get('top2'))} | {_fmt(t.get('top3'))} "
                         f"| {_fmt(t.get('mm_dist'))} | {_fmt(t.get('gesture_acc'))} |")
        tp = tx.get("text_probe")
        if tp:
            lines += ["", f"Text-only reference: a logistic-regression probe on the pooled `{tp['encoder']}` features "
                      f"of the {tp['n_train_captions']} train captions puts {tp['accuracy']:.3f} of the "
                      f"{tp['n_test_captions']} intentions above on the right gesture. No motion is involved: a "
                      "generator that sees the text through this encoder has little to go on where the probe fails."]
    if res.get("notes"):
        lines += ["", "Notes:", *[f"- {n}" for n in res["notes"]]]
    if res.get("checkpoints"):
        lines += ["", "Checkpoints: " + "; ".join(f"{k} `{v['path']}` ({v['stage']}, {v['preset']}, step {v['global_step']})"
                                                  for k, v in res["checkpoints"].items()) + "."]
    m = res["machine"]
    lines += ["", f"Machine: {m.get('cpu_model')}, {m.get('usable_cores')} usable cores, torch threads "
              f"{m.get('torch_threads')}; wall {res['wall_s']} s.", ""]
    return "\n".join(lines)


def plot_metrics(res: dict, path: Path) -> Path:
    """One bar chart per metric (systems on the x axis, std over seeds as error bars)."""
    from proact._lazy import require

    require("matplotlib", "the metrics plot")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sy = res["systems"]
    panels = [("audio", "fgd", "FGD ↓"), ("audio", "beat_align", "BeatAlign ↑"), ("audio", "div_k", "Div_k ↑"),
              ("audio", "beat_align_stress", "BeatAlign vs stresses ↑"), ("audio", "speed_corr", "Speed corr. ↑"),
              ("text", "top1", "R-precision@1 ↑"),
              ("text", "gesture_acc", "Gesture accuracy ↑"), ("text", "bertscore", "BERTScore ↑")]
    panels = [p for p in panels if any((sy[k].get(p[0], {}).get(p[1]) or {}).get("mean") is not None for k in sy)]
    fig, axes = plt.subplots(1, max(1, len(panels)), figsize=(3.2 * max(1, len(panels)), 3.6), squeeze=False)
    for ax, (grp, key, title) in zip(axes[0], panels, strict=False):
        names = [k for k in SYSTEM_LABELS if k in sy and (sy[k].get(grp, {}).get(key) or {}).get("mean") is not None]
        vals = [sy[k][grp][key]["mean"] for k in names]
        errs = [sy[k][grp][key]["std"] or 0.0 for k in names]
        ax.bar(range(len(names)), vals, yerr=errs, capsize=3, color="tab:blue")
        ax.set_xticks(range(len(names)), [sy[k]["label"].replace(", ", ",\n").replace(" (", "\n(") for k in names],
                      rotation=60, ha="right", fontsize=7)
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    from proact.cli import parse_overrides

    cfg = parse_overrides(list(argv or []), DEFAULTS)
    res = evaluate(cfg)
    print((Path(cfg["out"]) / "REPORT.md").read_text())
    print(f"wrote {Path(cfg['out']) / 'results.json'} in {res['wall_s']} s")
    return 0
