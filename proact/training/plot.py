"""``loss.png`` of a training run."""

from __future__ import annotations

import csv
from pathlib import Path


def read_val_losses(csv_dirs: list[Path]) -> list[tuple[int, float]]:
    """(step, val/loss) rows of Lightning's CSV logs (``<dir>/metrics.csv``), sorted by step."""
    val: list[tuple[int, float]] = []
    for d in csv_dirs:
        f = d / "metrics.csv"
        if f.exists():
            with f.open(newline="") as fh:
                val += [
                    (int(r["step"]), float(r["val/loss"])) for r in csv.DictReader(fh) if r.get("val/loss")
                ]
    return sorted(val)


def plot_losses(path: Path, history: list[dict[str, float]], csv_dirs: list[Path]) -> Path | None:
    """loss.png: the train loss per step (and val/loss from Lightning's CSV logs, if any);
    ``None`` without history or without matplotlib."""
    if not history:
        return None
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    val = read_val_losses(csv_dirs)
    fig, ax = plt.subplots(figsize=(6, 3.2), dpi=100)
    ax.plot([r["step"] for r in history], [r["loss"] for r in history], lw=0.8, label="train/loss")
    if val:
        ax.plot([v[0] for v in val], [v[1] for v in val], "o-", ms=3, label="val/loss")
    ax.set_xlabel("step")
    ax.set_ylabel("loss")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
