"""``results.json`` and ``summary.md`` of a training run."""

from __future__ import annotations

import json
import logging
import os
import platform
from pathlib import Path
from typing import Any

from proact.training.plot import plot_losses

log = logging.getLogger("proact.train")

SUMMARY_ROWS = (
    ("stage", "stage"),
    ("preset", "preset"),
    ("global_step", "global steps"),
    ("epochs", "epochs"),
    ("fit_seconds", "fit time (s)"),
    ("params_trainable", "trainable params"),
    ("params_total", "total params"),
    ("precision", "precision"),
    ("resumed_from", "resumed from"),
)


def loss_summary(history: list[dict[str, float]], k: int = 10) -> dict:
    """Mean train loss over the first and the last ``k`` logged steps (``k`` at most a third
    of the steps) and whether it fell; ``{}`` without history."""
    if not history:
        return {}
    losses = [r["loss"] for r in history]
    k = max(1, min(k, len(losses) // 3 or 1))
    first = sum(losses[:k]) / k
    last = sum(losses[-k:]) / k
    return {
        "steps_logged": len(losses),
        "first_step": int(history[0]["step"]),
        "last_step": int(history[-1]["step"]),
        "loss_start_mean": first,
        "loss_end_mean": last,
        "loss_window": k,
        "loss_ratio_end_over_start": last / first if first else None,
        "loss_fell": last < first,
    }


def param_counts(module: Any) -> tuple[int, int]:
    """(total, trainable) parameter counts of a module."""
    n_total = sum(p.numel() for p in module.parameters())
    n_train = sum(p.numel() for p in module.parameters() if p.requires_grad)
    return int(n_total), int(n_train)


def run_results(
    cfg: Any,
    trainer: Any,
    module: Any,
    *,
    corpus: str | None,
    fit_seconds: float,
    resumed_from: str | None,
    history: list[dict[str, float]],
    val: dict[str, float | None],
    files: dict[str, str],
) -> dict:
    """The results dict of a finished run (``val``: val_loss_initial/final/resumed_start)."""
    import torch

    n_total, n_train = param_counts(module)
    return {
        "stage": str(cfg.stage),
        "preset": module.export_config.get("preset"),
        "corpus": corpus,
        "global_step": int(trainer.global_step),
        "epochs": int(trainer.current_epoch),
        "fit_seconds": fit_seconds,
        "resumed_from": resumed_from,
        "params_total": n_total,
        "params_trainable": n_train,
        "precision": str(trainer.precision),
        "devices": int(trainer.num_devices),
        "train_loss": loss_summary(history),
        "val_loss_initial": val.get("val_loss_initial"),
        "val_loss_final": val.get("val_loss_final"),
        "val_loss_resumed_start": val.get("val_loss_resumed_start"),
        "callback_metrics": {k: float(v) for k, v in trainer.callback_metrics.items() if v.numel() == 1},
        "machine": {
            "platform": platform.platform(),
            "cpu_count": os.cpu_count(),
            "torch_threads": torch.get_num_threads(),
            "torch": torch.__version__,
        },
        "files": files,
    }


def write_summary(path: Path, res: dict) -> None:
    """summary.md: the run's key figures as a table, the loss plot and the files written."""
    lines = [f"# Training run: stage `{res['stage']}`", ""]
    lines += ["| item | value |", "|---|---|"]
    for k, label in SUMMARY_ROWS:
        if res.get(k) is not None:
            v = res[k]
            lines.append(f"| {label} | {v:.1f} |" if isinstance(v, float) else f"| {label} | {v} |")
    loss = res.get("train_loss", {})
    if loss:
        lines.append(
            f"| train loss, first {loss['loss_window']} steps (mean) | {loss['loss_start_mean']:.4f} |"
        )
        lines.append(f"| train loss, last {loss['loss_window']} steps (mean) | {loss['loss_end_mean']:.4f} |")
    for k in ("val_loss_initial", "val_loss_final"):
        if res.get(k) is not None:
            lines.append(f"| {k.replace('_', ' ')} | {res[k]:.4f} |")
    if res.get("files", {}).get("loss_plot"):
        lines += ["", "![loss curve](loss.png)"]
    lines += ["", "Files: " + ", ".join(f"`{Path(v).name}`" for v in res.get("files", {}).values()), ""]
    path.write_text("\n".join(lines))


def write_reports(out_dir: Path, results: dict, history: list[dict[str, float]]) -> None:
    """loss.png, results.json and summary.md into ``out_dir``; adds them to ``results["files"]``
    (results.json lists the plot, summary.md also itself and results.json)."""
    files = results["files"]
    plot = plot_losses(out_dir / "loss.png", history, sorted((out_dir / "csv").glob("version_*")))
    if plot:
        files["loss_plot"] = str(plot)
    (out_dir / "results.json").write_text(json.dumps(results, indent=2))
    files["results"] = str(out_dir / "results.json")
    files["summary"] = str(out_dir / "summary.md")
    write_summary(out_dir / "summary.md", results)
    log.info("results: %s", out_dir / "results.json")
