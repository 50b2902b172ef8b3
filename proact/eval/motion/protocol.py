"""The run of ``python -m proact.eval motion``: every system, seed and metric into results.json."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from proact.core.export import read_export
from proact.data.clips import ClipDataset
from proact.errors import DataError
from proact.eval.motion.baselines import (
    load_train,
    nn_audio_retrieval,
    per_clip_mean,
    random_train,
    significance,
)
from proact.eval.motion.beats import VARIANT_DEFS as BEAT_VARIANT_DEFS
from proact.eval.motion.corpus import (
    Corpus,
    caption_lists,
    generate_clips,
    load_corpus,
    load_eval_model,
    load_gen,
    load_text_corpus,
    noise_audio,
)
from proact.eval.motion.report import plot_metrics, report_markdown
from proact.eval.motion.scorers import AudioScorer, TextScorer, recaption_bertscore, text_probe
from proact.eval.motion.settings import (
    AUDIO_METRICS,
    DEFAULTS,
    NOT_MEASURED_VLM,
    PAIRED_METRICS,
    SYSTEM_LABELS,
    TEXT_METRICS,
    check_cfg,
)
from proact.eval.speed import machine_info


def _mean_std(values: list[float]) -> dict[str, Any]:
    v = [float(x) for x in values]
    finite = [x for x in v if math.isfinite(x)]
    if not finite:
        return {"per_seed": v, "mean": None, "std": None, "n": 0}
    std = float(np.std(finite, ddof=1)) if len(finite) > 1 else 0.0
    return {"per_seed": v, "mean": float(np.mean(finite)), "std": std, "n": len(finite)}


def evaluate(cfg: dict) -> dict[str, Any]:
    """Run the protocol of the module docstring; writes results.json, REPORT.md and a plot."""
    import torch

    cfg = {**DEFAULTS, **cfg}
    check_cfg(cfg)
    if cfg["threads"]:
        torch.set_num_threads(int(cfg["threads"]))
    t_start = time.perf_counter()
    out = Path(cfg["out"])
    progress = bool(cfg["progress"])
    seeds = list(range(int(cfg["seeds"])))

    corpus = load_corpus(cfg["data"], "data", int(cfg["max_clips"]))
    if corpus.n < 2:
        raise DataError(corpus.root / "manifest.json", "data: need at least 2 test clips (wrong-audio pairs)")
    gens = _generators(cfg, corpus)
    fgd_model = load_eval_model(cfg["fgd_ae"], "fgd_ae", corpus, "fgd_ae")
    tc, retrieval = load_text_corpus(cfg)  # checked before the (long) sampling starts
    scorer = AudioScorer(corpus, fgd_model, cfg)
    new = int(cfg["window"]) - int(cfg["overlap"])
    t_gen = (corpus.motion.shape[1] // new) * new
    notes: list[str] = []
    if getattr(scorer, "mean_speed_source", "train split") != "train split":
        notes.append(f"emage_bc: mean joint speed from the {scorer.mean_speed_source}")
    if corpus.fmt is None:
        notes.append(
            f"motion format '{corpus.manifest['motion_format'].get('name')}' has no skeleton in the library: "
            "BeatAlign and Div_kin (joint positions) are not measured"
        )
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
    baselines = _baseline_rows(cfg, corpus, scorer, t_gen, per_seed, notes)
    samples["gt"] = gt[:n_samp]
    fgd_floor = _fgd_floor(corpus, scorer, t_gen) if fgd_model is not None else None

    check: dict[str, Any] = {}
    _generated_rows(gens, seeds, corpus, scorer, per_seed, samples, n_samp, notes, check, progress)

    signif = _aggregate(cfg, per_seed, systems)
    if "controlnet" in systems:
        systems["controlnet"]["audio_note"] = (
            "no intention: identical to the backbone by construction (checked)"
        )

    text_info = _text_rows(cfg, out, tc, retrieval, gens, corpus, seeds, systems, samples, progress, notes)

    result = {
        "format": "proact-eval-motion/1",
        "config": {k: (str(v) if isinstance(v, Path) else v) for k, v in cfg.items()},
        "machine": machine_info(),
        "corpus": {
            "data": str(corpus.root),
            "corpus": corpus.manifest.get("corpus"),
            "test_clips": corpus.n,
            "frames_per_clip": t_gen,
            "motion_format": corpus.manifest["motion_format"].get("name"),
        },
        "protocol": _protocol(cfg, new),
        "fgd_gt_train": fgd_floor,
        "baselines": baselines,
        "significance": signif,
        "checkpoints": _checkpoint_info(cfg, gens),
        "systems": systems,
        "text": text_info,
        "checks": check,
        "notes": notes,
        "wall_s": round(time.perf_counter() - t_start, 1),
    }
    _write_outputs(cfg, out, result, samples, corpus)
    return result


def _generators(cfg: dict, corpus: Corpus) -> dict[str, Any]:
    """The streaming generators of every checkpoint given (``ckpt`` always)."""
    gens = {"backbone": load_gen(cfg["ckpt"], "ckpt", "backbone", corpus, cfg, int(cfg["steps"]))}
    for role, steps in (
        ("controlnet", cfg["steps"]),
        ("joint", cfg["steps"]),
        ("diffusion", cfg["ddim_steps"]),
    ):
        if cfg[role] is not None:
            gens[role] = load_gen(cfg[role], role, role, corpus, cfg, int(steps))
    return gens


def _generated_rows(
    gens: dict[str, Any],
    seeds: list[int],
    corpus: Corpus,
    scorer: AudioScorer,
    per_seed: dict[str, list[dict[str, Any]]],
    samples: dict[str, np.ndarray],
    n_samp: int,
    notes: list[str],
    check: dict[str, Any],
    progress: bool,
) -> None:
    """Every system x seed generated on the test clips and scored into ``per_seed`` (the first
    seed's first ``n_samp`` clips kept in ``samples``)."""
    from tqdm.auto import tqdm

    bar = tqdm(total=len(seeds) * len(gens), desc="systems x seeds", unit="run", disable=not progress)
    for s in seeds:
        motions: dict[str, np.ndarray] = {}
        for name, gen in gens.items():
            if name == "controlnet":
                motions[name] = _controlnet_rows(gen, corpus, s, motions, notes, check, progress)
            else:
                motions[name] = generate_clips(
                    gen, corpus.audio_agent, corpus.audio_user, s, desc=f"{name} seed {s}", progress=progress
                )
            # the ControlNet without intention is the backbone's very array: same scores, not recomputed
            same = name != "backbone" and motions[name] is motions.get("backbone")
            per_seed.setdefault(name, []).append(
                per_seed["backbone"][-1] if same else scorer.score(motions[name])
            )
            if s == 0:
                samples[name] = motions[name][:n_samp]
            bar.update(1)
        per_seed.setdefault("backbone_wrong_audio", []).append(scorer.score(motions["backbone"], wrong=True))
    bar.close()


def _controlnet_rows(
    gen: Any,
    corpus: Corpus,
    s: int,
    motions: dict[str, np.ndarray],
    notes: list[str],
    check: dict[str, Any],
    progress: bool,
) -> np.ndarray:
    """The ControlNet without intention: the branch is skipped and the stream is the backbone's;
    verified on clip 0, and generated separately only when it differs."""
    one = generate_clips(gen, corpus.audio_agent[:1], corpus.audio_user[:1], s, progress=False)
    diff = float(np.abs(one - motions["backbone"][:1]).max())
    check.setdefault("controlnet_no_intention_max_abs_diff", []).append(diff)
    if diff <= 1e-5:
        return motions["backbone"]
    notes.append(
        f"seed {s}: the ControlNet without intention differs from ckpt= by {diff:.3g} "
        "(another backbone?); its audio rows were generated separately"
    )
    return generate_clips(
        gen, corpus.audio_agent, corpus.audio_user, s, desc=f"controlnet seed {s}", progress=progress
    )


def _text_rows(
    cfg: dict,
    out: Path,
    tc: Corpus | None,
    retrieval: Any,
    gens: dict[str, Any],
    corpus: Corpus,
    seeds: list[int],
    systems: dict[str, dict[str, Any]],
    samples: dict[str, np.ndarray],
    progress: bool,
    notes: list[str],
) -> dict[str, Any]:
    """The text-control rows (a ControlNet or joint model and ``text_data=``), or why not measured."""
    text_info: dict[str, Any] = {"measured": False}
    text_gens = {k: g for k, g in gens.items() if k in ("controlnet", "joint")}
    if "controlnet" in text_gens and float(cfg["guidance"]) != 1.0:
        text_gens["controlnet_guided"] = load_gen(
            cfg["controlnet"],
            "controlnet",
            "controlnet",
            corpus,
            cfg,
            int(cfg["steps"]),
            guided=True,
            text_encoder=text_gens["controlnet"].text_encoder,
        )
    if tc is None:
        text_info["reason"] = "not measured: no text_data="
    elif not text_gens:
        text_info["reason"] = "not measured: no controlnet= or joint= checkpoint"
    else:
        text_info = _text_metrics(
            cfg, out, tc, retrieval, gens, text_gens, seeds, systems, samples, progress, notes
        )
    return text_info


def _write_outputs(
    cfg: dict, out: Path, result: dict[str, Any], samples: dict[str, np.ndarray], corpus: Corpus
) -> None:
    """results.json, samples.npz, REPORT.md and (``plot``) metrics.png under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(_jsonable(result), indent=1))
    np.savez_compressed(
        out / "samples.npz",
        **{f"{k}": v for k, v in samples.items()},  # type: ignore[arg-type]
        parents=np.asarray(corpus.fmt.skeleton.parents if corpus.fmt is not None else [], np.int64),
        motion_format=json.dumps(corpus.manifest["motion_format"]),
    )
    (out / "REPORT.md").write_text(report_markdown(result))
    if cfg["plot"]:
        plot_metrics(result, out / "metrics.png")


def _fgd_floor(corpus: Corpus, scorer: AudioScorer, t_gen: int) -> dict[str, Any] | None:
    """FGD of 5 random subsets of as many GT train clips as the test set has, vs GT test: the
    floor a perfect model could reach, paying the same small-sample price as the systems."""
    try:
        train = ClipDataset(corpus.root, "train").motion[:, :t_gen]
    except DataError:
        return None
    if len(train) < corpus.n:
        return None
    rng = np.random.default_rng(0)
    pairs = [scorer.fgd_with_trust(train[rng.choice(len(train), corpus.n, replace=False)]) for _ in range(5)]
    floors = [f for f, _ in pairs]
    return {
        "mean": float(np.mean(floors)),
        "std": float(np.std(floors, ddof=1)),
        "n": len(floors),
        "per_subset": floors,
        "clips_per_subset": corpus.n,
        "trust": pairs[0][1],
    }


def _aggregate(
    cfg: dict, per_seed: dict[str, list[dict[str, Any]]], systems: dict[str, dict[str, Any]]
) -> dict:
    """Mean ± std over seeds of every audio metric into ``systems``; the paired bootstrap."""
    for name, rows in per_seed.items():
        systems[name] = {"label": SYSTEM_LABELS[name], "audio": {}, "text": {}, "seeds": len(rows)}
        for m in AUDIO_METRICS:
            if rows and m in rows[0]:
                systems[name]["audio"][m] = _mean_std([r[m] for r in rows])
        if rows and rows[0].get("fgd_trust"):
            systems[name]["audio"]["fgd_trust"] = rows[0]["fgd_trust"]
        if rows and "clips_scored" in rows[0]:
            systems[name]["audio"]["clips_scored"] = rows[0]["clips_scored"]
            systems[name]["audio"]["beat_align_variant"] = rows[0]["beat_align_variant"]
            means = {m: per_clip_mean(rows, m) for m in PAIRED_METRICS}
            systems[name]["per_clip"] = {m: v.tolist() for m, v in means.items() if v is not None}
    return significance(
        per_seed,
        PAIRED_METRICS,
        "backbone",
        int(cfg["bootstrap_resamples"]),
        float(cfg["bootstrap_level"]),
        int(cfg["bootstrap_min_clips"]),
    )


def _protocol(cfg: dict, new: int) -> dict[str, Any]:
    """What each figure of results.json is, in words (the report's column definitions)."""
    return {
        "chunking": {"window": cfg["window"], "overlap": cfg["overlap"], "new_frames": new},
        "fgd": f"AE latent of 60-frame windows, hop {cfg['fgd_hop']}, generated vs GT test",
        "beat_align": f"variant {cfg['beat_variants'][0]} (the headline column); all variants: "
        f"{', '.join(cfg['beat_variants'])}",
        "beat_align_variants": {v: BEAT_VARIANT_DEFS[v] for v in cfg["beat_variants"]},
        "beat_align_proact": f"sigma {cfg['sigma']} s, averaged over {cfg['side']} beats, upper-body speed minima "
        "(each joint over its own mean) vs librosa onsets of the agent stream's onset strength",
        "div_k": "audio2photoreal temporal variance of the raw motion vector (np.var over time, mean)",
        "div_kinetic": "proact kinetic-feature diversity (np.gradient features, near-constant GT features "
        "left out), z-normalised with GT; closer to GT is better",
        "div_kinetic_bailando": "Bailando kinetic-feature diversity (utils/features/kinetic.py: all 3J "
        "features, +-2 frame window, frame time 1/fps; std + 1e-10); closer to GT is better",
        "every_clip_counts": "a clip without motion or audio beats scores 0 under every BeatAlign variant "
        "and is counted; NaN/Inf, too-short or mismatched clips are typed errors",
        "significance": f"per-clip paired differences vs the backbone (mean over seeds per clip), "
        f"{cfg['bootstrap_level']:.0%} percentile bootstrap ({cfg['bootstrap_resamples']} "
        f"resamples); separated = the interval excludes 0 (and >= {cfg['bootstrap_min_clips']} clips)",
        "wrong_audio": "clip i scored against clip (i + N/2) mod N",
    }


def _baseline_rows(
    cfg: dict,
    corpus: Corpus,
    scorer: AudioScorer,
    t_gen: int,
    per_seed: dict[str, list[dict[str, Any]]],
    notes: list[str],
) -> dict[str, Any]:
    """The nearest-neighbour retrieval and random-train-clip rows (see ``baselines``)."""
    if not cfg["baselines"]:
        return {"measured": False, "reason": "baselines=false"}
    train = load_train(corpus)
    if train is None or train.motion.shape[1] < t_gen:
        notes.append("no train split with clips as long as the test rows: no retrieval / random-train rows")
        return {"measured": False, "reason": "no usable train split"}
    nn, nn_idx = nn_audio_retrieval(corpus, train, t_gen)
    rnd, rnd_idx = random_train(corpus, train, t_gen, seed=0)
    per_seed["nn_retrieval"] = [scorer.score(nn)]
    per_seed["random_train"] = [scorer.score(rnd)]
    return {
        "measured": True,
        "train_clips": len(train),
        "nn_retrieval": {
            "feature": "time-mean of the z-normalised agent audio features (181-d), Euclidean",
            "train_index": nn_idx,
        },
        "random_train": {"seed": 0, "train_index": rnd_idx},
    }


def _text_metrics(
    cfg: dict,
    out: Path,
    tc: Corpus,
    retrieval: Any,
    gens: dict,
    text_gens: dict,
    seeds: list[int],
    systems: dict,
    samples: dict,
    progress: bool,
    notes: list[str],
) -> dict[str, Any]:
    from tqdm.auto import tqdm

    labels = [c.get("label", "") for c in tc.clips]
    caps_per_clip = caption_lists(tc)
    train_caps, all_caps = _corpus_captions(tc)
    tscorer = TextScorer(tc, retrieval, all_caps, str(cfg["r_precision"])) if retrieval is not None else None
    new = int(cfg["window"]) - int(cfg["overlap"])
    t_gen = (tc.motion.shape[1] // new) * new
    gt = tc.motion[:, :t_gen]
    used: list[str] = []
    per: dict[str, list[dict[str, Any]]] = {}
    # the audio-only backbone on the same prompts is the no-control reference (optional: it costs a system)
    gen_for_text = ({"backbone": gens["backbone"]} if cfg["text_backbone"] else {}) | text_gens
    last: dict[str, np.ndarray] = {}
    intents0: list[str] = []
    bar = tqdm(
        total=len(seeds) * len(gen_for_text), desc="text: systems x seeds", unit="run", disable=not progress
    )
    for s in seeds:
        intents = [caps[(s + i) % len(caps)] for i, caps in enumerate(caps_per_clip)]
        used += intents
        if s == 0:
            intents0 = intents
        if tscorer is not None:
            per.setdefault("gt", []).append(tscorer.score(gt, intents, labels, s))
        for name, gen in gen_for_text.items():
            na, nu = noise_audio(gen, tc.n, tc.motion.shape[1], s)
            motion = generate_clips(
                gen,
                na,
                nu,
                s,
                intentions=None if name == "backbone" else intents,
                desc=f"text {name} seed {s}",
                progress=progress,
            )
            if tscorer is not None:
                per.setdefault(name, []).append(tscorer.score(motion, intents, labels, s))
            if s == 0:
                last[name] = motion
                samples[f"text_{name}"] = motion[: int(cfg["n_samples"])]
            bar.update(1)
    bar.close()
    samples["text_gt"] = gt[: int(cfg["n_samples"])]
    _text_summaries(per, systems)
    if "backbone" in systems:
        systems["backbone"]["text_note"] = (
            "no intention (audio-only, noise audio): the chance-level reference"
        )
    info: dict[str, Any] = {
        "measured": True,
        "text_data": str(tc.root),
        "split": str(cfg["text_split"]),
        "test_clips": tc.n,
        "text_probe": text_probe(tc, text_gens, tscorer, used, labels * len(seeds)),
        "retrieval": None if tscorer is None else str(cfg["retrieval"]),
        "retrieval_reason": None if tscorer is not None else "not measured: no retrieval= checkpoint",
        "held_out_caption_fraction": float(np.mean([u not in train_caps for u in used])) if used else None,
        "r_precision_batch": min(32, tc.n),
        "r_precision_protocol": next((r[0].get("protocol") for r in per.values() if r), None),
        "labels": sorted(set(labels)),
        "intentions_seed0": intents0,
        "audio": "N(0, 1) noise in normalised units (as the ControlNet's training)",
    }
    info["bertscore"] = _bertscore(cfg, out, tc, {"gt": gt, **last}, intents0, systems)
    return info


def _corpus_captions(tc: Corpus) -> tuple[set[str], list[tuple[str, str]]]:
    """(the train split's captions, every (caption, label) of the corpus)."""
    train_caps: set[str] = set()
    all_caps: list[tuple[str, str]] = []
    for c in tc.manifest["clips"]:
        for k in c.get("captions") or []:
            all_caps.append((k, c.get("label", "")))
            if c["split"] == "train":
                train_caps.add(k)
    return train_caps, all_caps


def _text_summaries(per: dict[str, list[dict[str, Any]]], systems: dict) -> None:
    """Each system's text metrics over its seeds (mean, std) into ``systems``."""
    for name, rows in per.items():
        systems.setdefault(name, {"label": SYSTEM_LABELS[name], "audio": {}, "text": {}, "seeds": len(rows)})
        for m in TEXT_METRICS:
            if rows and m in rows[0]:
                systems[name]["text"][m] = _mean_std([r[m] for r in rows])
        if rows and "predicted_labels" in rows[0]:
            systems[name]["text"]["predicted_labels_seed0"] = rows[0]["predicted_labels"]


def _bertscore(
    cfg: dict, out: Path, tc: Corpus, seed0: dict[str, np.ndarray], intents0: list[str], systems: dict
) -> dict[str, Any]:
    """BERTScore of the VLM's recaptions of seed 0's motions (GT and the controlled systems; the
    audio-only backbone has no intention to recaption), or why it is not measured."""
    if cfg["recaption.base_url"] is None:
        return {"measured": False, "reason": NOT_MEASURED_VLM}
    motions = {k: v for k, v in seed0.items() if k != "backbone"}
    bs = recaption_bertscore(cfg, out, tc.fmt, motions, intents0)
    for name, r in bs.items():
        if name.startswith("_"):
            continue
        systems[name]["text"]["bertscore"] = _mean_std([r["bertscore"]])
        systems[name]["text"]["recaptions_seed0"] = r["captions"]
    return {"measured": True, **bs["_usage"], "seeds": [0]}


def _checkpoint_info(cfg: dict, gens: dict[str, Any]) -> dict[str, Any]:
    """Path, stage, preset and training step of every model the run used, and the audio
    guidance each generator ran with (read from the generator: the checkpoint's own sampling
    or ``audio_guidance*=``, whichever :func:`proact.inference.load_generator` applied)."""
    info = {}
    for role in ("ckpt", "controlnet", "joint", "diffusion", "fgd_ae", "retrieval"):
        if cfg[role] is not None:
            ex = read_export(cfg[role])
            info[role] = {
                "path": str(cfg[role]),
                "stage": ex["config"].get("stage"),
                "preset": ex["config"].get("preset"),
                "global_step": (ex.get("meta") or {}).get("global_step"),
            }
            gen = gens.get("backbone" if role == "ckpt" else role)
            if gen is not None and hasattr(gen, "audio_guidance"):
                info[role]["audio_guidance"] = {
                    "audio_guidance": gen.audio_guidance,
                    "audio_guidance_until": gen.audio_guidance_until,
                    "seam_blend": gen.seam_blend,
                }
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
