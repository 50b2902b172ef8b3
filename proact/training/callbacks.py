"""Training callbacks: a crash-safe loss history, sample renders, fault injection and a
per-rank trace.

The fault-injection callbacks exist to test the reliability guarantees for real (a killed
process that resumes, a NaN batch, a NaN loss); :class:`RankTrace` exists to test what each
DDP rank trains on and draws. They are harmless unless configured.
"""

from __future__ import annotations

import csv
import logging
import os
import signal
from pathlib import Path
from typing import Any

import lightning as L
import torch

from proact.render import render_motion

log = logging.getLogger(__name__)


class LossHistory(L.Callback):
    """Appends ``step,epoch,loss,lr`` to ``<dir>/loss_history.csv`` after every optimiser step.

    On the CPU each row is written and flushed at once, so a killed run keeps its curve. On
    an accelerator reading the loss is a host sync that stalls the device queue, so the rows
    are kept as device tensors and written every ``flush_every_n_steps`` steps (default
    ``trainer.log_every_n_steps``) with one sync, and always before a checkpoint is saved:
    a killed run still keeps every row up to its last checkpoint. On resume the rows at or
    after the restored global step (steps that were trained but not checkpointed) are
    dropped first, so the file is one curve without gaps or duplicates.

    Args:
        dirpath: the run folder.
        flush_every_n_steps: rows per write; ``None`` = 1 on the CPU, the trainer's
            ``log_every_n_steps`` on an accelerator.
    """

    FIELDS = ("step", "epoch", "loss", "lr")

    def __init__(
        self, dirpath: str, filename: str = "loss_history.csv", flush_every_n_steps: int | None = None
    ) -> None:
        self.path = Path(dirpath) / filename
        if flush_every_n_steps is not None and int(flush_every_n_steps) < 1:
            raise ValueError(f"flush_every_n_steps must be >= 1 or None, got {flush_every_n_steps}")
        self.flush_every_n_steps = None if flush_every_n_steps is None else int(flush_every_n_steps)
        self.every = 1
        self._fh: Any = None
        self._writer: Any = None
        self._pending: list[tuple[int, int, torch.Tensor, float]] = []

    def on_train_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        # on_train_start, not on_fit_start: only here are the loops (global step) restored
        if not trainer.is_global_zero:
            return
        if self.flush_every_n_steps is not None:
            self.every = self.flush_every_n_steps
        else:
            # lightning sets log_every_n_steps on the Trainer at run time (its logger connector)
            self.every = 1 if pl_module.device.type == "cpu" else max(1, int(trainer.log_every_n_steps))  # type: ignore[attr-defined]
        self.path.parent.mkdir(parents=True, exist_ok=True)
        start = trainer.global_step
        rows = []
        if self.path.exists():
            with self.path.open(newline="") as f:
                rows = [r for r in csv.DictReader(f) if int(r["step"]) < start]
        self._fh = self.path.open("w", newline="")
        self._writer = csv.DictWriter(self._fh, fieldnames=self.FIELDS)
        self._writer.writeheader()
        self._writer.writerows(rows)
        self._fh.flush()

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        # the rate this step uses (the scheduler has moved on by on_train_batch_end)
        self._lr = trainer.optimizers[0].param_groups[0]["lr"] if trainer.optimizers else float("nan")

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        if self._writer is None:
            return
        loss = outputs["loss"] if isinstance(outputs, dict) else outputs
        if loss is None:
            return
        lr = getattr(self, "_lr", float("nan"))
        self._pending.append((trainer.global_step - 1, trainer.current_epoch, loss.detach(), lr))
        if len(self._pending) >= self.every:
            self.flush()

    def flush(self) -> None:
        """Write the pending rows (one host sync for all their losses)."""
        if self._writer is None or not self._pending:
            return
        losses = torch.stack([p[2].reshape(()) for p in self._pending]).float().cpu().tolist()
        for (step, epoch, _, lr), loss in zip(self._pending, losses, strict=True):
            self._writer.writerow({"step": step, "epoch": epoch, "loss": f"{loss:.6g}", "lr": f"{lr:.6g}"})
        self._pending.clear()
        self._fh.flush()

    def on_save_checkpoint(self, trainer, pl_module, checkpoint) -> None:
        self.flush()

    def on_train_end(self, trainer, pl_module) -> None:
        self.flush()

    def teardown(self, trainer, pl_module, stage: str) -> None:
        self.flush()
        if self._fh is not None:
            self._fh.close()
            self._fh, self._writer = None, None

    @staticmethod
    def read(path: str | Path) -> list[dict[str, float]]:
        with Path(path).open(newline="") as f:
            return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


class RenderSamples(L.Callback):
    """Samples motion for a few validation clips and renders it into ``<dir>/samples/``.

    Runs at the end of training (and every ``every_n_epochs`` if > 0). Writes the
    denormalised motion (``.npy``) and, when :mod:`proact.render` is importable, a GIF per
    clip; a failure to render is logged as a warning and never stops training.
    """

    def __init__(
        self,
        dirpath: str,
        *,
        num_samples: int,
        steps: int,
        every_n_epochs: int = 0,
        fmt: str = "gif",
        max_frames: int = 60,
        seed: int = 0,
    ) -> None:
        self.dir = Path(dirpath) / "samples"
        self.num_samples, self.steps, self.every = int(num_samples), int(steps), int(every_n_epochs)
        self.fmt, self.max_frames, self.seed = fmt, int(max_frames), int(seed)
        self.written: list[str] = []

    def on_validation_epoch_end(self, trainer, pl_module) -> None:
        if self.every > 0 and not trainer.sanity_checking and (trainer.current_epoch + 1) % self.every == 0:
            self._render(trainer, pl_module)

    def on_train_end(self, trainer, pl_module) -> None:
        self._render(trainer, pl_module)

    def _val_batch(self, trainer) -> Any:
        dm = trainer.datamodule
        loaders = dm.val_dataloader() if dm is not None else trainer.val_dataloaders
        if isinstance(loaders, (list, tuple)):
            loaders = loaders[-1]  # joint: the text loader exercises both conditions
        return next(iter(loaders))

    @torch.no_grad()
    def _render(self, trainer, pl_module) -> None:
        if not trainer.is_global_zero or self.num_samples <= 0:
            return
        try:
            batch = self._val_batch(trainer)
            batch = pl_module.transfer_batch_to_device(batch, pl_module.device, 0)
            was_training = pl_module.training
            pl_module.eval()
            try:
                motion = pl_module.sample(batch, n=self.num_samples, steps=self.steps, seed=self.seed)
            finally:
                pl_module.train(was_training)
            self._write(pl_module, motion, batch, trainer.global_step)
        except Exception as exc:  # noqa: BLE001 - rendering is a by-product, never fatal
            log.warning(
                "sample rendering failed at step %d: %s: %s", trainer.global_step, type(exc).__name__, exc
            )

    def _write(self, pl_module, motion_norm: torch.Tensor, batch, step: int) -> None:
        import numpy as np

        self.dir.mkdir(parents=True, exist_ok=True)
        stats = pl_module.stats
        mean, std = stats.get("motion_mean"), stats.get("motion_std")
        x = motion_norm.float().cpu()
        if mean is not None and std is not None:
            x = x * std + mean
        captions = batch.get("caption") if isinstance(batch, dict) else None
        for i in range(x.shape[0]):
            stem = self.dir / f"step{step:07d}_{i}"
            np.save(stem.with_suffix(".npy"), x[i].numpy())
            self.written.append(str(stem.with_suffix(".npy")))
            # only human skeleton formats have a stick figure here; G1 angles need the robot's
            # own kinematics (the deployment check renders those), the .npy is still written
            if (pl_module.motion_format or {}).get("kind") != "human_expmap":
                continue
            title = f"step {step}" + (f": {captions[i]}" if captions and captions[i] else "")
            out = render_motion(
                x[i, : self.max_frames].numpy(),
                pl_module.motion_format,
                stem.with_suffix("." + self.fmt),
                title=title,
            )
            self.written.append(str(out))


class ExportSnapshots(L.Callback):
    """Writes ``<dir>/snapshots/model_step<N>.pt`` (the module's model.pt export, EMA
    weights included) when the global step reaches each of ``steps``: the points of a
    scaling curve along one run (its learning-rate schedule is the full run's)."""

    def __init__(self, dirpath: str, steps: list[int] | tuple[int, ...] = ()) -> None:
        self.dirpath = Path(dirpath) / "snapshots"
        self.steps = sorted({int(s) for s in steps})

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        step = int(trainer.global_step)
        if step in self.steps and trainer.is_global_zero:
            from proact.training.checkpoint import save_export

            self.dirpath.mkdir(parents=True, exist_ok=True)
            save_export(self.dirpath / f"model_step{step:07d}.pt", pl_module.export_dict())


class KillAtStep(L.Callback):
    """Kills its own process with SIGKILL when the global step reaches ``step`` (tests).

    It fires at the start of that step, i.e. after the checkpoint callbacks of the previous
    step ran, which mimics a machine dying mid-epoch right after ``last.ckpt`` was written.
    """

    def __init__(self, step: int) -> None:
        self.step = int(step)

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        if trainer.global_step >= self.step:
            log.warning(
                "KillAtStep: killing the process at global step %d (batch %d)", trainer.global_step, batch_idx
            )
            logging.shutdown()
            os.kill(os.getpid(), signal.SIGKILL)


class InjectNaN(L.Callback):
    """Poisons training at global step ``step`` (tests): ``target='batch'`` writes a NaN into
    ``batch[key]``, ``target='weights'`` writes a NaN into the first trainable parameter, so
    the loss itself becomes NaN."""

    def __init__(self, step: int, target: str = "batch", key: str = "motion") -> None:
        if target not in ("batch", "weights"):
            raise ValueError(f"target must be 'batch' or 'weights', got {target!r}")
        self.step, self.target, self.key = int(step), target, key

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        if trainer.global_step != self.step:
            return
        if self.target == "batch":
            t = batch[self.key] if self.key in batch else next(iter(batch.values()))[self.key]
            t.view(-1)[0] = float("nan")
        else:
            p = next(p for p in pl_module.parameters() if p.requires_grad)
            with torch.no_grad():
                p.view(-1)[0] = float("nan")


class RankTrace(L.Callback):
    """Writes ``<dir>/rank_trace/rank<r>.csv`` on every rank: per optimiser step the clips
    (``clip_id:start``) of this rank's batch and the first uniform number the step will
    draw from the global torch generator (tests of DDP data splitting and per-rank seeds).

    The draw is made on a forked generator state, so the run itself is unchanged; the first
    draw of a backbone step is :func:`proact.training.modules.augment_audio`'s.
    """

    FIELDS = ("step", "rank", "clips", "first_draw")

    def __init__(self, dirpath: str) -> None:
        self.dir = Path(dirpath) / "rank_trace"
        self._fh: Any = None
        self._writer: Any = None

    def on_train_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        path = self.dir / f"rank{trainer.global_rank}.csv"
        # append: a resumed run continues its own trace (steps tell the runs apart)
        new = not path.exists()
        self._fh = path.open("a", newline="")
        self._writer = csv.DictWriter(self._fh, fieldnames=self.FIELDS)
        if new:
            self._writer.writeheader()

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        if self._writer is None:
            return
        with torch.random.fork_rng(devices=[]):
            draw = float(torch.rand(()))
        b = batch["audio"] if isinstance(batch, dict) and isinstance(batch.get("audio"), dict) else batch
        clips = ";".join(f"{c}:{int(s)}" for c, s in zip(b["clip_id"], b["start"], strict=True))
        self._writer.writerow(
            {
                "step": trainer.global_step,
                "rank": trainer.global_rank,
                "clips": clips,
                "first_draw": repr(draw),
            }
        )
        self._fh.flush()

    def teardown(self, trainer, pl_module, stage: str) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh, self._writer = None, None

    @staticmethod
    def read(path: str | Path) -> list[dict[str, str]]:
        with Path(path).open(newline="") as f:
            return list(csv.DictReader(f))
