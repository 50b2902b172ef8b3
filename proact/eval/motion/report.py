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
