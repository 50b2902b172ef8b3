"""`python -m proact.train [key=value ...]`: train a stage with Hydra configs.

Examples::

    python -m proact.train                                  # small backbone on synthdyad, CPU
    python -m proact.train stage=controlnet backbone_ckpt=outputs/train/backbone/<time>/model.pt
    python -m proact.train stage=joint                      # joint-training ablation baseline
    python -m proact.train stage=diffusion                  # DDIM baseline backbone
    python -m proact.train trainer=gpu model=backbone_paper # bf16-mixed on one GPU
    python -m proact.train trainer=ddp trainer.devices=4    # DDP (add trainer.num_nodes=N)
    python -m proact.train trainer=ddp_cpu                  # DDP, 2 CPU processes (gloo)
    python -m proact.train logger=wandb                     # offline unless WANDB_API_KEY is set
    python -m proact.train debug=fast_dev                   # tiny model, few steps (tests)
    python -m proact.train hydra.run.dir=<old run> ckpt_path=last   # resume a run

The configs live in ``configs/`` at the repository top level (found as
``Path(__file__).parents[1] / "configs"``; set ``PROACT_CONFIG_DIR`` to use another tree).
Every run folder receives ``checkpoints/last.ckpt``, ``model.pt`` (weights-only loadable),
``loss_history.csv``, ``csv/`` Lightning metrics, ``results.json``, ``summary.md`` and
``loss.png``.

``train()`` follows the Lightning-Hydra template: the configs carry every setting (the data's
dims come in through ``${data_info:...}``, a ControlNet's base through ``${backbone_net:...}``,
see :mod:`proact.training.resolvers`); the jobs around the fit live in ``proact/training/``
(``shrink``, ``export``, ``resume``, ``validation``, ``report``, ``plot``).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

from proact.audio.layout import feature_config
from proact.core.constants import CONFIG_DIR
from proact.errors import ConfigError
from proact.training.export import export_config, write_model
from proact.training.instantiators import instantiate_group, route_lightning_logs
from proact.training.report import param_counts, run_results, write_reports
from proact.training.resolvers import register_resolvers, resolve_config
from proact.training.resume import resolve_ckpt_path
from proact.training.shrink import apply_shrink
from proact.training.validation import validation_loss

log = logging.getLogger("proact.train")


def _loss_history(callbacks: list) -> tuple[list[dict[str, float]], Path | None]:
    """The rows of the run's ``LossHistory`` callback file and its path (none: ``[], None``)."""
    from proact.training.callbacks import LossHistory  # imports lightning

    cb = next((c for c in callbacks if isinstance(c, LossHistory)), None)
    if cb is None:
        return [], None
    return (LossHistory.read(cb.path) if cb.path.exists() else []), cb.path


def _write_outputs(
    cfg: Any, out_dir: Path, trainer: Any, module: Any, motion_format: Any, callbacks: list
) -> tuple[dict[str, str], list[dict[str, float]]]:
    """model.pt (``cfg.export``, rank 0) and the run's files (last.ckpt, model.pt, the loss
    history) by key, with the loss-history rows."""
    files: dict[str, str] = {}
    if (out_dir / "checkpoints" / "last.ckpt").exists():
        files["last_ckpt"] = str(out_dir / "checkpoints" / "last.ckpt")
    if cfg.export and trainer.is_global_zero:
        files["model"] = str(write_model(out_dir / "model.pt", module, motion_format))
    history, history_path = _loss_history(callbacks)
    if history_path is not None:
        files["loss_history"] = str(history_path)
    return files, history


def _model_features(info: dict, tempogram: str | None) -> dict | None:
    """The features the runtime must compute for this model (it refuses others): the corpus'
    record, or the run's mode where the corpus has no speech features (the text corpus)."""
    features = info.get("features")
    if features is None and tempogram and (info.get("manifest") or {}).get("audio") == "gaussian_noise":
        features = feature_config(tempogram)
    if features is None:  # a corpus built before manifests recorded features: say so, claim nothing
        log.warning(
            "%s records no feature configuration: model.pt will not record one either (the runtime "
            "then only warns); rebuild the corpus to record it",
            info.get("root"),
        )
    return features


def _fit(cfg: Any, trainer: Any, module: Any, datamodule: Any, ckpt_path: str | None) -> tuple[dict, float]:
    """``trainer.fit`` between the configured validations -> (val losses, fit seconds)."""
    val: dict[str, float | None] = {}
    if cfg.initial_validation:
        # fresh run: the start of the val-loss curve; resumed run: the restored weights'
        # val loss, equal to the killed run's val loss at the checkpointed step (the val loss
        # uses fixed noise), which is how the tests check that the curve joins up
        key = "val_loss_initial" if ckpt_path is None else "val_loss_resumed_start"
        val[key] = validation_loss(trainer, module, datamodule, ckpt_path)
    t0 = time.perf_counter()
    trainer.fit(module, datamodule=datamodule, ckpt_path=ckpt_path)
    fit_seconds = time.perf_counter() - t0
    if cfg.final_validation:
        val["val_loss_final"] = validation_loss(trainer, module, datamodule)
    return val, fit_seconds


def train(cfg: Any) -> dict:
    """Run one training stage from a composed config; returns the results dict.

    Writes ``config.yaml``, ``model.pt``, ``results.json``, ``summary.md`` and ``loss.png``
    into ``cfg.paths.output_dir``.
    """
    import lightning as L
    import torch
    from hydra.utils import instantiate
    from lightning.pytorch.utilities import rank_zero_only
    from omegaconf import OmegaConf

    from proact.training.data import ensure_corpora  # these two import lightning
    from proact.training.distributed import RankSeed

    route_lightning_logs()
    out_dir = Path(cfg.paths.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    L.seed_everything(int(cfg.seed), workers=True, verbose=False)

    tempogram = cfg.get("tempogram")
    info = ensure_corpora(
        OmegaConf.to_container(cfg.data, resolve=True),
        cfg.prepare_missing_data,
        int(cfg.data_seed),
        tempogram=tempogram,
    )
    apply_shrink(cfg)
    cfg = resolve_config(cfg)  # the data's dims and a ControlNet's base read in here, once
    # DDP: the other ranks re-run this script into the same folder. rank_zero_only.rank is
    # set on the function object at run time by lightning, so its stubs do not declare it
    if rank_zero_only.rank == 0:  # type: ignore[attr-defined]
        OmegaConf.save(cfg, out_dir / "config.yaml")

    datamodule = instantiate(cfg.data)
    # the stats the batches are actually normalised with (a ControlNet uses its backbone's)
    stats = datamodule.export_stats() if hasattr(datamodule, "export_stats") else info["stats"]
    module = instantiate(cfg.model)
    exported = export_config(cfg, module, info.get("corpus"))
    exported["features"] = _model_features(info, tempogram)
    module.set_export_info(exported, info["motion_format"], stats)

    # RankSeed is not a config entry: a run without it would train every DDP rank on the same noise
    callbacks = [*instantiate_group(cfg.get("callbacks")), RankSeed(int(cfg.seed))]
    loggers = instantiate_group(cfg.get("logger"))
    trainer: L.Trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)
    ckpt_path = resolve_ckpt_path(cfg.ckpt_path, cfg.auto_resume, out_dir)
    n_total, n_train = param_counts(module)
    log.info(
        "stage=%s preset=%s params=%.2fM (trainable %.2fM) out=%s",
        cfg.stage,
        module.export_config["preset"],
        n_total / 1e6,
        n_train / 1e6,
        out_dir,
    )

    val, fit_seconds = _fit(cfg, trainer, module, datamodule, ckpt_path)

    files, history = _write_outputs(cfg, out_dir, trainer, module, info["motion_format"], callbacks)
    results = run_results(
        cfg,
        trainer,
        module,
        corpus=info.get("corpus"),
        fit_seconds=fit_seconds,
        resumed_from=ckpt_path,
        history=history,
        val=val,
        files=files,
    )
    if trainer.is_global_zero:
        write_reports(out_dir, results, history)
    return results


def main() -> None:
    """Console entry point (`python -m proact.train`, `proact-train`)."""
    import hydra

    register_resolvers()  # `--cfg job --resolve` and the run itself read ${data_info:...}
    if not (CONFIG_DIR / "train.yaml").exists():
        raise ConfigError(f"{CONFIG_DIR}: no train.yaml here; set PROACT_CONFIG_DIR to the configs/ folder")

    @hydra.main(version_base="1.3", config_path=str(CONFIG_DIR), config_name="train")
    def _run(cfg) -> None:
        train(cfg)

    _run()


if __name__ == "__main__":
    main()
