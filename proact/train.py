"""`python -m proact.train [key=value ...]`: train a stage with Hydra configs.

Examples::

    python -m proact.train                                  # small backbone on synthdyad, CPU
    python -m proact.train stage=controlnet backbone_ckpt=outputs/train/backbone/<time>/model.pt
    python -m proact.train stage=joint                      # joint-training ablation baseline
    python -m proact.train stage=diffusion                  # DDIM baseline backbone
    python -m proact.train trainer=gpu model=backbone_paper # bf16-mixed on one GPU
    python -m proact.train trainer=ddp trainer.devices=4    # DDP (add trainer.num_nodes=N)
    python -m proact.train logger=wandb                     # offline unless WANDB_API_KEY is set
    python -m proact.train debug=fast_dev                   # tiny model, few steps (tests)
    python -m proact.train hydra.run.dir=<old run> ckpt_path=last   # resume a run

The configs live in ``configs/`` at the repository top level (found as
``Path(__file__).parents[1] / "configs"``; set ``PROACT_CONFIG_DIR`` to use another tree).
Every run folder receives ``checkpoints/last.ckpt``, ``model.pt`` (weights-only loadable),
``loss_history.csv``, ``csv/`` Lightning metrics, ``results.json``, ``summary.md`` and
``loss.png``.
"""

from __future__ import annotations

import json
import logging
import os
import platform
import time
from pathlib import Path
from typing import Any

from proact.errors import CheckpointError, ConfigError

log = logging.getLogger("proact.train")

CONFIG_DIR = Path(os.environ.get("PROACT_CONFIG_DIR", Path(__file__).resolve().parents[1] / "configs"))


def _plain(node: Any) -> Any:
    from omegaconf import DictConfig, ListConfig, OmegaConf

    if isinstance(node, (DictConfig, ListConfig)):
        return OmegaConf.to_container(node, resolve=True)
    return node


def _fill_dims(cfg, info: dict) -> None:
    """Write the corpus' dims (and the backbone's architecture) into the model config."""
    from omegaconf import OmegaConf, open_dict

    net = cfg.model.net
    with open_dict(cfg):
        if "preset" in net and OmegaConf.is_missing(net, "motion_dim"):
            net.motion_dim = info["motion_dim"]
        if "preset" in net and "audio_dim" in net and OmegaConf.is_missing(net, "audio_dim"):
            net.audio_dim = info["audio_dim"]
        base = net.get("base")
        if "backbone_ckpt" in net and (net.get("backbone_ckpt") or base is None):  # around a trained backbone
            ckpt = net.backbone_ckpt
            if not ckpt:
                raise ConfigError(
                    f"stage={cfg.stage} needs a trained backbone: add backbone_ckpt=<run folder, "
                    "model.pt or last.ckpt of a `python -m proact.train` (stage=backbone) run>"
                )
            from proact.training.nets import backbone_net_config

            net.base = backbone_net_config(str(ckpt), motion_dim=info["motion_dim"])
            net.expect_motion_format = info["motion_format"]
        elif base is not None and "preset" in base and OmegaConf.is_missing(base, "motion_dim"):
            base.motion_dim = info["motion_dim"]
            if OmegaConf.is_missing(base, "audio_dim"):
                base.audio_dim = info["audio_dim"]


def _apply_shrink(cfg) -> None:
    """debug=fast_dev: force a tiny DiT and small batches wherever the config has them."""
    from omegaconf import DictConfig, open_dict

    shrink = cfg.get("shrink")
    if not shrink:
        return

    def visit(node, in_data: bool) -> None:
        if not isinstance(node, DictConfig):
            return
        with open_dict(node):
            if not in_data and "preset" in node and "overrides" in node:
                if shrink.get("preset"):
                    node.preset = shrink.preset
                if shrink.get("overrides"):
                    node.overrides = dict(shrink.overrides)
            if not in_data and node.get("expect_preset") and shrink.get("preset"):
                node.expect_preset = shrink.preset  # the debug backbone is the shrunk one
            if in_data and "batch_size" in node and shrink.get("batch_size"):
                node.batch_size = int(shrink.batch_size)
            if in_data and "num_workers" in node and shrink.get("num_workers") is not None:
                node.num_workers = int(shrink.num_workers)
        for k in list(node.keys()):
            child = node._get_node(k)
            if child is not None and not child._is_interpolation():
                visit(child, in_data)

    visit(cfg.model, in_data=False)
    visit(cfg.data, in_data=True)


def _export_net_config(net_cfg: dict) -> dict:
    """The net config as stored in model.pt: weights are in the file, so no backbone path."""
    net_cfg = dict(net_cfg)
    for k in ("backbone_ckpt", "expect_preset", "expect_motion_format"):
        if k in net_cfg:
            net_cfg[k] = None
    return net_cfg


def _preset_of(net_cfg: dict) -> str | None:
    if "preset" in net_cfg:
        return net_cfg["preset"]
    base = net_cfg.get("base") or {}
    return base.get("preset")


def _resolve_ckpt_path(cfg, out_dir: Path) -> str | None:
    last = out_dir / "checkpoints" / "last.ckpt"
    if cfg.ckpt_path in (None, "", "null"):
        if cfg.auto_resume and last.exists():
            log.info("auto-resume: %s exists, continuing from it", last)
            return str(last)
        return None
    if str(cfg.ckpt_path) == "last":
        if not last.exists():
            raise CheckpointError(f"{last}: ckpt_path=last but this run folder has no last.ckpt "
                                  "(pass hydra.run.dir=<the run folder to resume>)")
        return str(last)
    p = Path(str(cfg.ckpt_path))
    if not p.exists():
        raise CheckpointError(f"{p}: checkpoint to resume from does not exist")
    return str(p)


def _instantiate_dict(node) -> list:
    from hydra.utils import instantiate

    out: list = []
    if node is None:
        return out
    for _, sub in node.items():
        if sub is not None and "_target_" in sub:
            out.append(instantiate(sub))
    return out


def _loss_summary(history: list[dict[str, float]], k: int = 10) -> dict:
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


def _write_summary(path: Path, res: dict) -> None:
    lines = [f"# Training run: stage `{res['stage']}`", ""]
    lines += ["| item | value |", "|---|---|"]
    keys = [("stage", "stage"), ("preset", "preset"), ("global_step", "global steps"),
            ("epochs", "epochs"), ("fit_seconds", "fit time (s)"), ("params_trainable", "trainable params"),
            ("params_total", "total params"), ("precision", "precision"), ("resumed_from", "resumed from")]
    for k, label in keys:
        if res.get(k) is not None:
            v = res[k]
            lines.append(f"| {label} | {v:.1f} |" if isinstance(v, float) else f"| {label} | {v} |")
    loss = res.get("train_loss", {})
    if loss:
        lines.append(f"| train loss, first {loss['loss_window']} steps (mean) | {loss['loss_start_mean']:.4f} |")
        lines.append(f"| train loss, last {loss['loss_window']} steps (mean) | {loss['loss_end_mean']:.4f} |")
    for k in ("val_loss_initial", "val_loss_final"):
        if res.get(k) is not None:
            lines.append(f"| {k.replace('_', ' ')} | {res[k]:.4f} |")
    if res.get("files", {}).get("loss_plot"):
        lines += ["", "![loss curve](loss.png)"]
    lines += ["", "Files: " + ", ".join(f"`{Path(v).name}`" for v in res.get("files", {}).values()), ""]
    path.write_text("\n".join(lines))


def train(cfg) -> dict:
    """Run one training stage from a composed config; returns the results dict.

    Writes ``results.json`` and ``summary.md`` into ``cfg.paths.output_dir``.
    """
    import lightning as L
    import torch
    from hydra.utils import instantiate
    from omegaconf import OmegaConf, open_dict

    from proact.training.callbacks import LossHistory
    from proact.training.checkpoint import load_model, save_export
    from proact.training.data import corpus_info, iter_roots, prepare_corpus
    from proact.training.nets import dit_config_dict

    if logging.getLogger().handlers:  # Hydra set up logging: no second copy of Lightning's lines
        for name in ("lightning", "lightning.pytorch", "lightning.fabric"):
            lg = logging.getLogger(name)
            for h in list(lg.handlers):
                if type(h) is logging.StreamHandler:
                    lg.removeHandler(h)
            lg.propagate = True
    out_dir = Path(cfg.paths.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if cfg.get("threads"):
        torch.set_num_threads(int(cfg.threads))
    L.seed_everything(int(cfg.seed), workers=True, verbose=False)

    roots = list(dict.fromkeys(iter_roots(_plain(cfg.data))))
    if not roots:
        raise ConfigError("data config names no corpus 'root'")
    for root in roots:
        if not (Path(root) / "manifest.json").exists():
            if not cfg.prepare_missing_data:
                raise ConfigError(f"{root}: corpus is missing and prepare_missing_data=false")
            prepare_corpus(root, seed=int(cfg.get("data_seed", 0)))
    infos = [corpus_info(r) for r in roots]
    info = infos[0]
    for other in infos[1:]:
        if other["motion_format"] != info["motion_format"]:
            raise ConfigError(f"corpora {info['root']} and {other['root']} use different motion formats")

    _apply_shrink(cfg)
    _fill_dims(cfg, info)
    with open_dict(cfg):
        if "total_steps" in cfg.model and not cfg.model.total_steps:
            cfg.model.total_steps = int(cfg.trainer.get("max_steps") or 0)
    OmegaConf.save(cfg, out_dir / "config.yaml", resolve=True)

    datamodule = instantiate(cfg.data)
    if hasattr(datamodule, "export_stats"):
        # the stats the batches are actually normalised with (a ControlNet uses its backbone's)
        info = dict(info, stats=datamodule.export_stats())
    module = instantiate(cfg.model)
    net_cfg = _plain(cfg.model.net)
    export_config = {
        "stage": str(cfg.stage),
        "preset": _preset_of(net_cfg),
        "net": _export_net_config(net_cfg),
        "dit": dit_config_dict(module.net),
        "module": str(cfg.model._target_),
        "data": {k: v for k, v in _plain(cfg.data).items() if not isinstance(v, dict) and k != "root"},
        "text_encoder": _plain(cfg.model.get("text_encoder")),
        "corpus": info.get("corpus"),
    }
    export_config.update(module.export_extra())
    module.set_export_info(export_config, info["motion_format"], info["stats"])

    callbacks = _instantiate_dict(cfg.get("callbacks"))
    loggers = _instantiate_dict(cfg.get("logger"))
    trainer: L.Trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)

    ckpt_path = _resolve_ckpt_path(cfg, out_dir)
    n_total = sum(p.numel() for p in module.parameters())
    n_train = sum(p.numel() for p in module.parameters() if p.requires_grad)
    log.info("stage=%s preset=%s params=%.2fM (trainable %.2fM) out=%s", cfg.stage, export_config["preset"],
             n_total / 1e6, n_train / 1e6, out_dir)

    val_initial = val_resumed = None
    if cfg.get("initial_validation") and trainer.limit_val_batches != 0:
        # fresh run: the start of the val-loss curve; resumed run: the restored weights'
        # val loss, equal to the killed run's val loss at the checkpointed step (the val loss
        # uses fixed noise), which is how the tests check that the curve joins up
        out = trainer.validate(module, datamodule=datamodule, ckpt_path=ckpt_path, verbose=False)
        if ckpt_path is None:
            val_initial = _val_loss(out)
        else:
            val_resumed = _val_loss(out)

    t0 = time.perf_counter()
    trainer.fit(module, datamodule=datamodule, ckpt_path=ckpt_path)
    fit_seconds = time.perf_counter() - t0

    val_final = None
    if cfg.final_validation and trainer.limit_val_batches != 0:
        val_final = _val_loss(trainer.validate(module, datamodule=datamodule, verbose=False))

    files: dict[str, str] = {}
    last = out_dir / "checkpoints" / "last.ckpt"
    if last.exists():
        files["last_ckpt"] = str(last)
    if cfg.export and trainer.is_global_zero:
        model_pt = save_export(out_dir / "model.pt", module.export_dict())
        load_model(model_pt, expect_preset=export_config["preset"], expect_motion_format=info["motion_format"])
        files["model"] = str(model_pt)
    hist_cb = next((c for c in callbacks if isinstance(c, LossHistory)), None)
    history = LossHistory.read(hist_cb.path) if hist_cb and hist_cb.path.exists() else []
    if hist_cb:
        files["loss_history"] = str(hist_cb.path)

    results = {
        "stage": str(cfg.stage),
        "preset": export_config["preset"],
        "corpus": info.get("corpus"),
        "global_step": int(trainer.global_step),
        "epochs": int(trainer.current_epoch),
        "fit_seconds": fit_seconds,
        "resumed_from": ckpt_path,
        "params_total": int(n_total),
        "params_trainable": int(n_train),
        "precision": str(trainer.precision),
        "devices": int(trainer.num_devices),
        "train_loss": _loss_summary(history),
        "val_loss_initial": val_initial,
        "val_loss_final": val_final,
        "val_loss_resumed_start": val_resumed,
        "callback_metrics": {k: float(v) for k, v in trainer.callback_metrics.items() if v.numel() == 1},
        "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(),
                    "torch_threads": torch.get_num_threads(), "torch": torch.__version__},
        "files": files,
    }
    if trainer.is_global_zero:
        plot = _plot_losses(out_dir / "loss.png", history, sorted((out_dir / "csv").glob("version_*")))
        if plot:
            files["loss_plot"] = str(plot)
        (out_dir / "results.json").write_text(json.dumps(results, indent=2))
        files["results"] = str(out_dir / "results.json")
        files["summary"] = str(out_dir / "summary.md")
        _write_summary(out_dir / "summary.md", results)
        log.info("results: %s", out_dir / "results.json")
    return results


def _plot_losses(path: Path, history: list[dict[str, float]], csv_dirs: list[Path]) -> Path | None:
    """loss.png: the train loss per step (and val/loss from Lightning's CSV logs, if any)."""
    if not history:
        return None
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    import csv

    val: list[tuple[int, float]] = []
    for d in csv_dirs:
        f = d / "metrics.csv"
        if f.exists():
            with f.open(newline="") as fh:
                val += [(int(r["step"]), float(r["val/loss"])) for r in csv.DictReader(fh) if r.get("val/loss")]
    fig, ax = plt.subplots(figsize=(6, 3.2), dpi=100)
    ax.plot([r["step"] for r in history], [r["loss"] for r in history], lw=0.8, label="train/loss")
    if val:
        val.sort()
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


def _val_loss(outputs: Any) -> float | None:
    for d in outputs or []:
        if "val/loss" in d:
            return float(d["val/loss"])
    return None


def main() -> None:
    """Console entry point (`python -m proact.train`, `proact-train`)."""
    import hydra

    if not (CONFIG_DIR / "train.yaml").exists():
        raise ConfigError(f"{CONFIG_DIR}: no train.yaml here; set PROACT_CONFIG_DIR to the configs/ folder")

    @hydra.main(version_base="1.3", config_path=str(CONFIG_DIR), config_name="train")
    def _run(cfg) -> None:
        train(cfg)

    _run()


if __name__ == "__main__":
    main()
