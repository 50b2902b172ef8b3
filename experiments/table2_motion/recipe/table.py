"""Tables and the scaling curve of the recipe study (``study.py table``; see study.py).

A training seed's figure is its eval's mean over sampling seeds; the table gives the mean
+- std (ddof 1) of that over training seeds (``n`` = how many), the paired per-clip
difference to the nearest-neighbour retrieval baseline per training seed (95 % bootstrap
interval of the eval; "sep." when it excludes 0 for every training seed), and the training
CPU-seconds.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from proact.errors import DataError

FIGS = (
    ("speed_corr", "Speed corr."),
    ("beat_align_stress", "BeatAlign vs GT stresses"),
    ("beat_align", "BeatAlign [proact]"),
    ("fgd", "FGD"),
)


def read_rows(study: Path) -> list[dict[str, Any]]:
    """The rows of ``study/runs.jsonl``, all scored on one test split (else DataError: a mean
    over rows of two splits, or a lead against two retrieval baselines, would mean nothing)."""
    path = study / "runs.jsonl"
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    splits = sorted({int(r["test_clips"]) for r in rows})
    if len(splits) > 1:
        raise DataError(
            path, f"rows scored on test splits of {splits} clips; keep one split per study folder"
        )
    return rows


def _ms(vals: list[float]) -> dict[str, Any]:
    a = np.asarray(vals, np.float64)
    return {"mean": float(a.mean()), "std": float(a.std(ddof=1)) if len(a) > 1 else None, "n": len(a)}


def _cell(s: dict[str, Any], digits: int = 3) -> str:
    """mean +- std over training seeds (n), [+- std over sampling seeds] when known."""
    out = (
        f"{s['mean']:.{digits}f}"
        + (f" +- {s['std']:.{digits}f}" if s["std"] is not None else "")
        + f" (n={s['n']})"
    )
    return out + (f" [+- {s['sampling_std']:.{digits}f}]" if s.get("sampling_std") is not None else "")


def group(rows: list[dict[str, Any]]) -> dict[tuple[str, int, int], list[dict[str, Any]]]:
    """(variant, run length, step) -> the rows of its training seeds."""
    out: dict[tuple[str, int, int], list[dict[str, Any]]] = {}
    for r in rows:
        out.setdefault((r["variant"], r["run_steps"], r["step"]), []).append(r)
    return out


def ablation(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One entry per (variant, run length) at its final step."""
    table = []
    for (variant, run_steps, step), rs in sorted(group(rows).items()):
        if step != run_steps:
            continue
        entry: dict[str, Any] = {
            "variant": variant,
            "steps": step,
            "train_seeds": sorted(r["train_seed"] for r in rs),
            "overrides": rs[0]["overrides"],
        }
        for m, _ in FIGS:
            entry[m] = _ms([r["backbone"][m] for r in rs if m in r["backbone"]])
            # the std over sampling seeds of each training seed's eval, averaged over training seeds
            entry[m]["sampling_std"] = float(np.mean([r["backbone_seed_std"][m] for r in rs]))
            vs = [r["vs_nn_retrieval"].get(m) for r in rs if r["vs_nn_retrieval"].get(m)]
            # row - backbone in the eval: the backbone's lead is its negative
            entry[f"{m}_lead_vs_nn"] = [
                {
                    "diff": -v["diff"],
                    "lo": -v["hi"],
                    "hi": -v["lo"],
                    "separated": bool(v["separated"]) and v["diff"] < 0,
                }
                for v in vs
            ]
        entry["wrong_audio_speed_corr"] = _ms([r["backbone_wrong_audio"]["speed_corr"] for r in rs])
        entry["cpu_s"] = _ms([r["compute"]["cpu_s"] for r in rs if r.get("compute")])
        entry["nn_retrieval"] = rs[0]["nn_retrieval"]
        table.append(entry)
    return table


def ablation_md(table: list[dict[str, Any]]) -> str:
    """Cells: mean +- std over training seeds (n = training seeds) [+- std over the eval's sampling seeds]."""
    head = [
        "Recipe",
        "Steps",
        *[n for _, n in FIGS],
        "Speed corr. lead vs NN [95 % CI per training seed]",
        "Stress BeatAlign lead vs NN [95 % CI]",
        "Wrong-audio speed corr.",
        "Training CPU-s",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for e in table:
        leads, stress = (
            "; ".join(
                f"{v['diff']:+.3f} [{v['lo']:+.3f}, {v['hi']:+.3f}]" + (" sep." if v["separated"] else "")
                for v in e[f"{m}_lead_vs_nn"]
            )
            or "not paired (an eval before the stress pairing)"
            for m in ("speed_corr", "beat_align_stress")
        )
        cells = [
            e["variant"],
            str(e["steps"]),
            *[_cell(e[m], 1 if m == "fgd" else 3) for m, _ in FIGS],
            leads,
            stress,
            _cell(e["wrong_audio_speed_corr"]),
            _cell(e["cpu_s"], 0),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    if table:
        nn = table[0]["nn_retrieval"]
        lines += [
            "",
            "NN audio retrieval on the same test split: "
            + ", ".join(f"{n} {nn[m]:.3f}" for m, n in FIGS if m in nn)
            + ".",
        ]
    return "\n".join(lines) + "\n"


def scaling(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """variant/run length -> steps and per-step mean +- std over training seeds of the two figures."""
    curves: dict[str, Any] = {}
    for (variant, run_steps, step), rs in sorted(group(rows).items()):
        c = curves.setdefault(
            f"{variant} ({run_steps}-step run)", {"variant": variant, "run_steps": run_steps, "points": []}
        )
        c["points"].append(
            {
                "step": step,
                **{m: _ms([r["backbone"][m] for r in rs]) for m in ("speed_corr", "beat_align_stress")},
            }
        )
    # the compute curve proper: every run's last point (its schedule fully decayed), per variant
    ends: dict[str, list[tuple[int, list[dict[str, Any]]]]] = {}
    for (variant, run_steps, step), rs in sorted(group(rows).items()):
        if step == run_steps:
            ends.setdefault(variant, []).append((step, rs))
    for variant, pts in ends.items():
        if len(pts) > 1:
            curves[f"{variant} (end of each run)"] = {
                "variant": variant,
                "run_steps": None,
                "points": [
                    {
                        "step": step,
                        **{
                            m: _ms([r["backbone"][m] for r in rs])
                            for m in ("speed_corr", "beat_align_stress")
                        },
                    }
                    for step, rs in pts
                ],
            }
    return curves


def plot_scaling(curves: dict[str, Any], nn: dict[str, float], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, (m, name) in zip(axes, FIGS[:2], strict=False):
        for label, c in curves.items():
            if len(c["points"]) < 2:  # one-point ranking runs stay in scaling.json and the table
                continue
            xs = [p["step"] for p in c["points"]]
            ys = [p[m]["mean"] for p in c["points"]]
            es = [p[m]["std"] or 0.0 for p in c["points"]]
            ax.errorbar(xs, ys, yerr=es, marker="o", capsize=3, label=label)
        if m in nn:
            ax.axhline(nn[m], color="grey", ls="--", label="NN audio retrieval")
        ax.set_xlabel("training steps (batch 16 unless the recipe says)")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Backbone (small preset) on the synthdyad test split; mean +- std over training seeds")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_tables(study: Path, dest: Path) -> dict[str, str]:
    rows = read_rows(study)
    dest.mkdir(parents=True, exist_ok=True)
    table = ablation(rows)
    (dest / "ablation.json").write_text(json.dumps(table, indent=1) + "\n")
    (dest / "ablation.md").write_text(ablation_md(table))
    curves = scaling(rows)
    (dest / "scaling.json").write_text(json.dumps(curves, indent=1) + "\n")
    plot_scaling(curves, rows[0]["nn_retrieval"] if rows else {}, dest / "scaling.png")
    return {k: str(dest / k) for k in ("ablation.md", "ablation.json", "scaling.json", "scaling.png")}
