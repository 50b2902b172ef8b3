"""The human-readable outputs of a run: REPORT.md (the Table 2 layout) and metrics.png."""

from __future__ import annotations

from pathlib import Path

from proact._lazy import require
from proact.eval.motion.settings import NOT_MEASURED_VLM, SYSTEM_LABELS

# ----------------------------------------------------------------------------- report


def _fmt(ms: dict | None, digits: int = 3, empty: str = "-") -> str:
    if not ms or ms.get("mean") is None:
        return empty
    if ms.get("n", 1) > 1:
        return f"{ms['mean']:.{digits}f} ± {ms['std']:.{digits}f}"
    return f"{ms['mean']:.{digits}f}"


def _text_section(res: dict, order: list[str]) -> list[str]:
    """The text-control table (R-precision, MM-Dist, gesture accuracy) and the text-only probe."""
    sy = res["systems"]
    lines: list[str] = []
    tx = res.get("text") or {}
    lines += ["", "## Text control (held-out paraphrased captions, retrieval model)", ""]
    if not tx.get("measured"):
        lines.append(tx.get("reason", "not measured"))
    elif tx.get("retrieval") is None:
        lines.append(tx.get("retrieval_reason", "not measured"))
    else:
        lines += [
            f"{tx['test_clips']} {tx.get('split', 'test')} clips of `{tx['text_data']}`; held-out caption fraction "
            f"{tx['held_out_caption_fraction']:.2f}; {tx['audio']}; R-precision in batches of "
            f"{tx.get('r_precision_batch')} (chance R@1 = {1 / max(1, tx.get('r_precision_batch') or 1):.3f}; "
            f"protocol: {tx.get('r_precision_protocol')}); "
            f"{len(tx['labels'])} gesture labels (chance accuracy {1 / max(1, len(tx['labels'])):.3f}). "
            "Speed / Accel. / GT: mean joint speed and acceleration over the GT clips' (a row that "
            "follows its caption by over-acting it reads well above 1).",
            "",
            "| System | R@1 ↑ | R@2 ↑ | R@3 ↑ | MM-Dist ↓ | Gesture accuracy ↑ | Speed / GT → 1 | Accel. / GT → 1 |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for k in order:
            t = sy[k].get("text", {})
            if "top1" not in t:
                continue
            label = (
                sy[k]["label"]
                + (" (no intention)" if k == "backbone" else "")
                + ("" if tx.get("r_precision_protocol") == "t2m" else " [not the T2M protocol]")
            )
            lines.append(
                f"| {label} | {_fmt(t.get('top1'))} | {_fmt(t.get('top2'))} | {_fmt(t.get('top3'))} "
                f"| {_fmt(t.get('mm_dist'))} | {_fmt(t.get('gesture_acc'))} "
                f"| {_fmt(t.get('speed_ratio'))} | {_fmt(t.get('accel_ratio'))} |"
            )
        tp = tx.get("text_probe")
        if tp:
            lines += [
                "",
                f"Text-only reference: a logistic-regression probe on the pooled `{tp['encoder']}` features "
                f"of the {tp['n_train_captions']} train captions puts {tp['accuracy']:.3f} of the "
                f"{tp['n_test_captions']} intentions above on the right gesture. No motion is involved: a "
                "generator that sees the text through this encoder has little to go on where the probe fails.",
            ]
    return lines


def report_markdown(res: dict) -> str:
    sy = res["systems"]
    order = [k for k in SYSTEM_LABELS if k in sy]
    bs_info = (res.get("text") or {}).get("bertscore") or {}
    bs_empty = "-" if bs_info.get("measured") else NOT_MEASURED_VLM
    c = res["corpus"]
    variants = list(res["config"].get("beat_variants") or ["proact"])
    lines = [
        "# Motion evaluation (Table 2 protocol)",
        "",
        f"Corpus `{c['corpus']}` ({c['test_clips']} test clips x {c['frames_per_clip']} frames, format "
        f"`{c['motion_format']}`); {res['config']['seeds']} seed(s), {res['config']['steps']} Euler steps"
        f" (DDIM {res['config']['ddim_steps']}), streaming window {res['config']['window']} / overlap "
        f"{res['config']['overlap']}"
        + (
            f"; ControlNet guidance {res['config']['guidance']:g} up to flow time {res['config']['guidance_until']:g}"
            if float(res["config"].get("guidance", 1.0)) != 1.0
            else ""
        )
        + ". Mean ± std over seeds.",
        "",
        *column_definitions(res),
        "",
        audio_header(variants),
        "|" + "---|" * (10 + len(variants)),
    ]
    for k in order:
        if sy[k].get("audio"):  # a text-only system (the guided ControlNet) has its row in the text table
            lines.append(audio_row(k, sy[k], variants, bs_empty, res.get("fgd_gt_train")))
    gta = sy.get("gt", {}).get("audio", {})
    if gta.get("clips_scored") is not None:
        na = (gta.get("clips_without_audio_beats") or {}).get("mean") or 0
        lines += [
            "",
            f"Every clip counts: {gta['clips_scored']} clips scored in every row; {na:g} test clip(s) "
            "without audio onsets (scored 0 under every variant); clips without motion beats are in the "
            "last column (scored 0).",
        ]
    lines += fgd_lines(res) + significance_lines(res, variants)
    lines += _text_section(res, order)
    if res.get("notes"):
        lines += ["", "Notes:", *[f"- {n}" for n in res["notes"]]]
    if res.get("checkpoints"):
        lines += [
            "",
            "Checkpoints: "
            + "; ".join(
                f"{k} `{v['path']}` ({v['stage']}, {v['preset']}, step {v['global_step']}"
                f"{_guidance_note(v.get('audio_guidance'))})"
                for k, v in res["checkpoints"].items()
            )
            + ".",
        ]
    m = res["machine"]
    lines += [
        "",
        f"Machine: {m.get('cpu_model')}, {m.get('usable_cores')} usable cores, torch threads "
        f"{m.get('torch_threads')}; wall {res['wall_s']} s.",
        "",
    ]
    return "\n".join(lines)


DIV_NOTE = "→ GT"  # diversity: closer to GT's is better, not higher (jitter raises it)
COLUMN_DEFS = {
    "fgd": "FGD ↓: Frechet distance of the FGD autoencoder's latents of 60-frame windows (hop 30) of the normalised "
    "motion, generated vs GT test (the Frechet distance of Yoon et al. 2020 / EMAGE; our own extractor, so "
    "values compare only within this table). N = windows per set, d = latent dimension, floor = GT train vs "
    "GT test at the same N",
    "div_k": "Div_k (→ GT: closer to GT is better): audio2photoreal's temporal variance of the raw motion vector "
    "(utils/eval.py), the paper's Div_k",
    "bertscore": "BERTScore ↑: the paper's re-captioning by a vision-language model, BERTScore F1 against the "
    "intention",
    "audio_side": "BeatAlign (audio side) ↑: the proact variant averaged over audio onsets",
    "stress": "BeatAlign vs GT stresses ↑: the proact variant's motion beats against synthdyad's stressed-syllable onsets",
    "speed_corr": "Speed corr. ↑: Pearson correlation of the upper-body speed envelope with the GT clip of the same "
    "audio (proact's own)",
    "div_kinetic": "Div_kin [proact] (→ GT): kinetic-feature diversity, near-constant GT features left out",
    "div_kinetic_bailando": "Div_kin [bailando] (→ GT): Bailando utils/metrics_new.py on utils/features/kinetic.py "
    "(all 3J features, z-normalised with GT's mean and std + 1e-10)",
    "no_beats": "No motion beats: clips without motion beats per BeatAlign variant (each scored 0, never dropped)",
}


def _count(ms: dict | None) -> str:
    return "-" if not ms or ms.get("mean") is None else f"{ms['mean']:g}"


def _guidance_note(g: dict | None) -> str:
    """``, audio guidance 2 below t = 0.3, seam blend 6 frames`` for a checkpoint sampled with
    them, else nothing."""
    g = g or {}
    out = ""
    if float(g.get("audio_guidance") or 1.0) != 1.0:
        out += f", audio guidance {g['audio_guidance']:g} below t = {g['audio_guidance_until']:g}"
    if int(g.get("seam_blend") or 0):
        out += f", seam blend {int(g['seam_blend'])} frames"
    return out


def column_definitions(res: dict) -> list[str]:
    """One line per Table 2 column: which published definition it follows."""
    defs = (res.get("protocol") or {}).get("beat_align_variants") or {}
    out = ["Columns (which published definition each follows):", ""]
    out += [f"- BeatAlign ↑ [{v}]: {d}" for v, d in defs.items()]
    out += [f"- {d}" for d in COLUMN_DEFS.values()]
    return out


def audio_header(variants: list[str]) -> str:
    ba = " | ".join(f"BeatAlign ↑ [{v}]" for v in variants)
    return (
        f"| System | FGD ↓ | {ba} | Div_k {DIV_NOTE} | BERTScore ↑ | BeatAlign (audio side) ↑ "
        f"| BeatAlign vs GT stresses ↑ | Speed corr. ↑ | Div_kin [proact] {DIV_NOTE} "
        f"| Div_kin [bailando] {DIV_NOTE} | No motion beats ({'/'.join(variants)}) |"
    )


def _fgd_cell(k: str, a: dict, floor: dict | None) -> str:
    tr = a.get("fgd_trust") or {}
    trust = (
        (
            f" (N {tr['n_gen']}, d {tr['latent_dim']}"
            + (f", floor {floor['mean']:.2f}" if floor else "")
            + (", N < 10 d" if tr.get("warning") else "")
            + ")"
        )
        if tr
        else ""
    )
    if k == "gt":
        return "0 (reference)" + trust
    return _fmt(a.get("fgd"), 2) + (" (= backbone)" if k == "controlnet" else "") + trust


def audio_row(k: str, sys_: dict, variants: list[str], bs_empty: str, floor: dict | None) -> str:
    a, t = sys_.get("audio", {}), sys_.get("text", {})
    wrong = k.endswith("wrong_audio")
    bas = " | ".join(_fmt(a.get(f"beat_align_{v}")) for v in variants)
    bert = _fmt(t.get("bertscore"), 4, empty=bs_empty if k in ("gt", "controlnet", "joint") else "-")
    nb = "/".join(_count(a.get(f"clips_without_motion_beats_{v}")) for v in variants)
    return (
        f"| {sys_['label']} | {'-' if wrong else _fgd_cell(k, a, floor)} | {bas} "
        f"| {'-' if wrong else _fmt(a.get('div_k'))} | {bert} | {_fmt(a.get('beat_align_audio_side'))} "
        f"| {_fmt(a.get('beat_align_stress'))} | {_fmt(a.get('speed_corr'))} "
        f"| {'-' if wrong else _fmt(a.get('div_kinetic'))} | {'-' if wrong else _fmt(a.get('div_kinetic_bailando'))} "
        f"| {nb} of {a.get('clips_scored', '?')} |"
    )


def fgd_lines(res: dict) -> list[str]:
    """The FGD floor and, where N < 10 x the latent dimension, the warning."""
    out = []
    fl = res.get("fgd_gt_train")
    if fl is not None:
        tr = fl.get("trust") or {}
        out += [
            "",
            f"FGD floor (GT train clips vs GT test clips, same extractor, {fl['n']} random subsets of "
            f"{fl['clips_per_subset']} train clips, N {tr.get('n_gen')} windows): {fl['mean']:.2f} ± {fl['std']:.2f}.",
        ]
    warn = next(
        (
            s["audio"]["fgd_trust"]["warning"]
            for s in res["systems"].values()
            if (s.get("audio", {}).get("fgd_trust") or {}).get("warning")
        ),
        None,
    )
    if warn:
        out += ["", f"**FGD warning:** {warn}."]
    return out


def significance_lines(res: dict, variants: list[str]) -> list[str]:
    """Paired per-clip differences against the backbone with their bootstrap intervals."""
    sig = res.get("significance") or {}
    if not sig:
        return []
    metrics = [f"beat_align_{v}" for v in variants] + ["beat_align_stress", "speed_corr"]
    names = [f"BeatAlign [{v}]" for v in variants] + ["BeatAlign vs stresses", "Speed corr."]
    level = (res.get("config") or {}).get("bootstrap_level", 0.95)
    n_min = (res.get("config") or {}).get("bootstrap_min_clips", 10)
    few = res["corpus"]["test_clips"] < n_min
    out = [
        "",
        f"Paired per-clip differences vs the backbone (row - backbone, mean over seeds per clip; "
        f"{level:.0%} bootstrap interval; **separated** only where the interval excludes 0"
        + (
            f"; {res['corpus']['test_clips']} test clips < {n_min}: nothing is marked separated"
            if few
            else ""
        )
        + "):",
        "",
        "| System | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for k in [k for k in SYSTEM_LABELS if k in sig]:
        cells = []
        for m in metrics:
            r = sig[k].get(m)
            cells.append(
                "-"
                if r is None or r.get("lo") is None or r["lo"] != r["lo"]
                else f"{r['diff']:+.3f} [{r['lo']:+.3f}, {r['hi']:+.3f}]"
                + (" **separated**" if r["separated"] else "")
            )
        out.append(f"| {res['systems'][k]['label']} | " + " | ".join(cells) + " |")
    return out


def plot_metrics(res: dict, path: Path) -> Path:
    """One bar chart per metric (systems on the x axis, std over seeds as error bars)."""

    require("matplotlib", "the metrics plot")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sy = res["systems"]
    panels = [
        ("audio", "fgd", "FGD ↓"),
        ("audio", "beat_align", "BeatAlign ↑"),
        ("audio", "div_k", "Div_k ↑"),
        ("audio", "beat_align_stress", "BeatAlign vs stresses ↑"),
        ("audio", "speed_corr", "Speed corr. ↑"),
        ("text", "top1", "R-precision@1 ↑"),
        ("text", "gesture_acc", "Gesture accuracy ↑"),
        ("text", "bertscore", "BERTScore ↑"),
    ]
    panels = [
        p for p in panels if any((sy[k].get(p[0], {}).get(p[1]) or {}).get("mean") is not None for k in sy)
    ]
    fig, axes = plt.subplots(1, max(1, len(panels)), figsize=(3.2 * max(1, len(panels)), 3.6), squeeze=False)
    for ax, (grp, key, title) in zip(axes[0], panels, strict=False):
        names = [
            k
            for k in SYSTEM_LABELS
            if k in sy and (sy[k].get(grp, {}).get(key) or {}).get("mean") is not None
        ]
        vals = [sy[k][grp][key]["mean"] for k in names]
        errs = [sy[k][grp][key]["std"] or 0.0 for k in names]
        ax.bar(range(len(names)), vals, yerr=errs, capsize=3, color="tab:blue")
        ax.set_xticks(
            range(len(names)),
            [sy[k]["label"].replace(", ", ",\n").replace(" (", "\n(") for k in names],
            rotation=60,
            ha="right",
            fontsize=7,
        )
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
