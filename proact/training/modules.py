"""Thin LightningModules: the network is built from config and injected as ``net``.

Stages (one module each, picked by ``configs/stage/<name>.yaml`` through ``model._target_``):

* ``backbone`` -- :class:`BackboneModule`: audio -> motion conditional flow matching (CFM)
  with the paper's audio augmentation: in 30 % of mini-batches the whole batch's audio is
  replaced by N(0, I) noise (the "no speech" signal the ControlNet stage later trains on),
  otherwise each sample's audio is dropped (zeroed = the train-set mean after normalisation)
  with p = 0.2.
* ``controlnet`` -- :class:`ControlNetModule`: the frozen backbone inside
  :class:`proact.motion.controlnet.ControlNetDiT`, trained on text-motion clips whose audio
  is N(0, I) noise for every sample.
* ``joint`` -- :class:`JointModule`: the paper's joint-training ablation. Design: the same
  ControlNetDiT architecture (base + copy + text adapter, so parameter count and text path
  are identical to the disentangled model) but nothing is frozen and it starts from scratch;
  every step sums the CFM loss of one audio-motion batch (no text, audio augmentation as the
  backbone) and one text-motion batch (noise audio, caption). Audio and text therefore share
  and compete for the same weights, which is what the ablation measures.
* ``diffusion`` -- :class:`DiffusionModule`: the DDIM baseline's epsilon-prediction DDPM
  loss on the same DiT.
* later stages (``fgd_ae``, ``retrieval``) subclass :class:`ProactModule` and implement
  :meth:`ProactModule.compute_loss`; ``configs/stage/<name>.yaml`` + ``configs/model/...``
  select them -- nothing else needs registering.

Every step checks the batch and the loss: a NaN/Inf in either raises
:class:`proact.errors.TrainingError` naming the global step and the batch index.
"""

from __future__ import annotations

import copy
import logging
import math
from collections.abc import Callable, Mapping
from typing import Any

import lightning as L
import torch
import torch.nn.functional as F
from torch import Tensor

from proact.errors import ConfigError, DataError, TrainingError
from proact.motion.audio_guidance import sampling_defaults
from proact.motion.controlnet import NULL_CAPTION
from proact.motion.diffusion import ddim_sample, ddpm_loss
from proact.motion.flow import SMOOTH_SPACES, TIME_SAMPLINGS, cfm_loss, euler_sample
from proact.motion.model_guidance import check_model_guidance, model_guidance_shift
from proact.training.checkpoint import make_export, stats_to_tensors, to_plain

log = logging.getLogger(__name__)


def find_nonfinite(batch: Any, prefix: str = "") -> tuple[str, int] | None:
    """First tensor in a (nested) batch holding NaN/Inf: (its key path, count), or None."""
    if isinstance(batch, Tensor):
        if batch.is_floating_point() and not bool(torch.isfinite(batch).all()):
            return prefix or "batch", int((~torch.isfinite(batch)).sum())
        return None
    if isinstance(batch, Mapping):
        for k, v in batch.items():
            hit = find_nonfinite(v, f"{prefix}.{k}" if prefix else str(k))
            if hit:
                return hit
    elif isinstance(batch, (list, tuple)):
        for i, v in enumerate(batch):
            hit = find_nonfinite(v, f"{prefix}[{i}]")
            if hit:
                return hit
    return None


class ProactModule(L.LightningModule):
    """Shared plumbing: optimiser + warm-up/cosine schedule, finite checks, export metadata.

    Args:
        net: the network (instantiated from ``model.net``).
        optimizer: a partial optimiser (``_partial_: true``) called with the trainable
            parameters; default AdamW(lr=1e-4).
        warmup_steps: linear learning-rate warm-up.
        decay: ``"cosine"`` to decay to ``min_lr_ratio`` at ``total_steps``, or ``"none"``.
        total_steps: schedule length (``trainer.max_steps``); <= 0 disables the decay.
        val_seed: the validation loss uses fixed noise/flow times per batch (seeded with
            ``val_seed + batch_idx``) so that its curve compares across epochs and runs.
        finite_check_every_n_steps: how often the NaN/Inf check of the training batches and
            losses reads its result back to the host. ``None`` = every step on the CPU (a
            read costs nothing there), ``trainer.log_every_n_steps`` on an accelerator,
            where each read would stall the device queue; a deferred check still names
            the first bad step and runs before every checkpoint is written, so no
            checkpoint holds weights trained on a non-finite loss.
        ema_decay: decay of the weight average exported in model.pt (0 = off).
        sampling: the exported network's sampling defaults (``audio_guidance``,
            ``audio_guidance_until``; see :mod:`proact.motion.audio_guidance`), stored as
            ``config.sampling`` of model.pt.
    """

    stage: str = "base"

    def __init__(
        self,
        net: torch.nn.Module,
        optimizer: Callable[..., torch.optim.Optimizer] | None = None,
        warmup_steps: int = 0,
        decay: str = "none",
        total_steps: int = 0,
        min_lr_ratio: float = 0.1,
        val_seed: int = 1234,
        finite_check_every_n_steps: int | None = None,
        ema_decay: float = 0.0,
        sampling: Mapping[str, Any] | None = None,
        **extra: Any,
    ) -> None:
        super().__init__()
        if extra:
            raise ConfigError(f"{type(self).__name__}: unknown options {sorted(extra)}")
        if decay not in ("none", "cosine"):
            raise ConfigError(f"decay must be 'none' or 'cosine', got {decay!r}")
        self.net = net
        if not 0.0 <= float(ema_decay) < 1.0:
            raise ConfigError(f"ema_decay must be in [0, 1), got {ema_decay}")
        self.ema_decay = float(ema_decay)
        # how the exported network is sampled by default (model.pt config.sampling, read by
        # proact.inference.load_generator): the backbone's audio guidance
        self.sampling = sampling_defaults(sampling)
        # a frozen copy registered as a submodule: saved in last.ckpt, moved with the module,
        # never in the optimiser (trainable_parameters skips requires_grad=False)
        self.ema_net = copy.deepcopy(net).requires_grad_(False) if self.ema_decay > 0 else None
        if self.ema_net is not None:  # only then: checkpoints of runs without EMA keep their keys
            self.register_buffer("ema_updates", torch.zeros((), dtype=torch.long))
        self.optimizer_factory = optimizer
        self.warmup_steps, self.decay = int(warmup_steps), decay
        self.total_steps, self.min_lr_ratio = int(total_steps or 0), float(min_lr_ratio)
        self.val_seed = int(val_seed)
        if finite_check_every_n_steps is not None and int(finite_check_every_n_steps) < 1:
            raise ConfigError(
                f"finite_check_every_n_steps must be >= 1 or null, got {finite_check_every_n_steps}"
            )
        self.finite_check_every_n_steps = (
            None if finite_check_every_n_steps is None else int(finite_check_every_n_steps)
        )
        self._pending_finite: list[tuple[int, int, Tensor]] = []
        self.export_config: dict = {}
        self.motion_format: dict = {}
        self.stats: dict = {}

    # ----- export metadata (set by proact.train before fit; kept in every .ckpt) -------------
    def set_export_info(
        self, config: Mapping[str, Any], motion_format: Mapping[str, Any], stats: Mapping[str, Any]
    ) -> None:
        self.export_config = to_plain(dict(config))
        self.motion_format = to_plain(dict(motion_format))
        self.stats = stats_to_tensors(stats)

    def export_extra(self) -> dict:
        """Stage-specific entries merged into the exported ``config`` (e.g. the noise schedule)."""
        return {}

    def exported_net(self) -> torch.nn.Module:
        """The network model.pt holds: the weight average when ``ema_decay`` > 0."""
        return self.ema_net if self.ema_net is not None else self.net

    @torch.no_grad()
    def update_ema(self) -> None:
        """One EMA step over the trainable weights (buffers and frozen parts are copied)."""
        if self.ema_net is None:
            return
        count = self.get_buffer("ema_updates")
        n = int(count)
        d = min(self.ema_decay, (1.0 + n) / (10.0 + n))
        for e, w in zip(self.ema_net.parameters(), self.net.parameters(), strict=True):
            if w.requires_grad:
                e.lerp_(w.detach().to(e.dtype), 1.0 - d)
            else:
                e.copy_(w)
        for eb, wb in zip(self.ema_net.buffers(), self.net.buffers(), strict=True):
            eb.copy_(wb)
        count += 1

    def optimizer_step(self, *args: Any, **kwargs: Any) -> None:
        # right after the weights move, before any on_train_batch_end callback (last.ckpt,
        # snapshots) reads the module: a checkpoint of step n holds n EMA updates
        super().optimizer_step(*args, **kwargs)
        self.update_ema()

    def export_dict(self) -> dict:
        return make_export(
            self.exported_net().state_dict(),
            self.export_config,
            self.motion_format,
            self.stats,
            meta={"global_step": int(self.global_step), "epoch": int(self.current_epoch)},
        )

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        # a deferred finite check settles first: no checkpoint of weights trained on NaN
        self.check_pending_finite()
        if self.export_config:
            checkpoint["proact_export"] = {
                "config": self.export_config,
                "motion_format": self.motion_format,
                "stats": self.stats,
                "meta": {},
            }

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        info = checkpoint.get("proact_export")
        if info and not self.export_config:
            self.set_export_info(info["config"], info["motion_format"], info["stats"])

    # ----- the per-stage part ----------------------------------------------------------------
    def compute_loss(
        self, batch: Any, generator: torch.Generator | None = None, dataloader_idx: int = 0
    ) -> tuple[Tensor, dict[str, Tensor]]:
        """(loss, extra metrics to log) for one batch; augmentations only when training."""
        raise NotImplementedError

    def _check_batch(self, batch: Any, batch_idx: int, where: str) -> None:
        hit = find_nonfinite(batch)
        if hit:
            key, n = hit
            raise TrainingError(
                f"{where} step {self.global_step}, batch {batch_idx}: input '{key}' has {n} NaN/Inf "
                "value(s); check the corpus (its stats.npz and shards) and the data module"
            )

    def finite_check_interval(self) -> int:
        """Steps between host reads of the finite checks (see ``finite_check_every_n_steps``)."""
        if self.finite_check_every_n_steps is not None:
            return self.finite_check_every_n_steps
        if self.device.type == "cpu":
            return 1
        trainer = self._trainer
        # lightning sets log_every_n_steps on the Trainer at run time (its logger connector)
        return max(1, int(trainer.log_every_n_steps)) if trainer is not None else 1  # type: ignore[attr-defined]

    def check_pending_finite(self) -> None:
        """Read the deferred finite checks back (one host sync) and raise for the first bad step."""
        if not self._pending_finite:
            return
        ok = torch.stack([f for _, _, f in self._pending_finite]).cpu().tolist()
        pending, self._pending_finite = self._pending_finite, []
        for (step, batch_idx, _), good in zip(pending, ok, strict=True):
            if not good:
                raise TrainingError(
                    f"training step {step}, batch {batch_idx}: the loss or an input of this batch is NaN/Inf "
                    f"(found by the finite check read every {self.finite_check_interval()} steps; "
                    "+model.finite_check_every_n_steps=1 stops at the step itself and names the input); "
                    "lower the learning rate or check the corpus"
                )

    def on_train_end(self) -> None:
        self.check_pending_finite()

    def training_step(self, batch: Any, batch_idx: int) -> Tensor:
        immediate = self.finite_check_interval() == 1
        if immediate:
            self._check_batch(batch, batch_idx, "training")
        loss, extra = self.compute_loss(batch)
        if immediate:
            if not bool(torch.isfinite(loss)):
                raise TrainingError(
                    f"training step {self.global_step}, batch {batch_idx}: loss is {loss.item()} "
                    "(non-finite); lower the learning rate or check the inputs of this batch"
                )
        else:
            self._pending_finite.append((int(self.global_step), batch_idx, all_finite(batch, loss)))
            if len(self._pending_finite) >= self.finite_check_interval():
                self.check_pending_finite()
        bs = _batch_size(batch)
        self.log("train/loss", loss, prog_bar=True, on_step=True, on_epoch=False, batch_size=bs)
        for k, v in extra.items():
            self.log(f"train/{k}", v, on_step=True, on_epoch=False, batch_size=bs)
        return loss

    def validation_step(self, batch: Any, batch_idx: int, dataloader_idx: int = 0) -> Tensor:
        self._check_batch(batch, batch_idx, "validation")
        gen = torch.Generator(device=self.device).manual_seed(
            self.val_seed + batch_idx + 7919 * dataloader_idx
        )
        loss, extra = self.compute_loss(batch, generator=gen, dataloader_idx=dataloader_idx)
        bs = _batch_size(batch)
        name = self.val_loss_name(dataloader_idx)
        # sync_dist: under DDP each rank validates a share of the batches; the logged value
        # is the mean over all of them (a no-op in one process)
        self.log(
            name, loss, prog_bar=True, on_epoch=True, batch_size=bs, add_dataloader_idx=False, sync_dist=True
        )
        for k, v in extra.items():
            self.log(f"val/{k}", v, on_epoch=True, batch_size=bs, add_dataloader_idx=False, sync_dist=True)
        return loss

    def val_loss_name(self, dataloader_idx: int) -> str:
        return "val/loss"

    # ----- sampling (sample renders, quick checks) -------------------------------------------
    def sample_condition(self, batch: Any, n: int) -> tuple[tuple, dict]:
        """Positional and keyword conditioning of ``net`` for the first ``n`` clips of ``batch``."""
        raise NotImplementedError

    @torch.no_grad()
    def sample(self, batch: Any, n: int = 2, steps: int = 20, seed: int = 0) -> Tensor:
        """Normalised motion (n, W, D) sampled for the first ``n`` clips of ``batch`` (no prefix)."""
        args, kwargs = self.sample_condition(batch, n)
        motion = batch["motion"][:n]
        gen = torch.Generator(device=motion.device).manual_seed(seed)
        x0 = torch.randn(motion.shape, generator=gen, device=motion.device, dtype=motion.dtype)

        def v_fn(x, t, prefix_len=None):
            return self.net(x, t, *args, prefix_len=prefix_len, **kwargs)

        out = euler_sample(v_fn, x0, steps=steps)
        assert isinstance(out, Tensor)
        return out

    # ----- optimisation ------------------------------------------------------------------------
    def trainable_parameters(self) -> list[torch.nn.Parameter]:
        return [p for p in self.parameters() if p.requires_grad]

    def param_groups(self, lr: float) -> list[dict[str, Any]] | None:
        """Optimiser parameter groups with their own learning rates (None = one group)."""
        return None

    def configure_optimizers(self):
        params = self.trainable_parameters()
        if not params:
            raise ConfigError(f"{type(self).__name__}: no trainable parameters")
        base_lr = (
            float(getattr(self.optimizer_factory, "keywords", {}).get("lr", 1e-4))
            if self.optimizer_factory
            else 1e-4
        )
        groups = self.param_groups(base_lr)
        if groups is not None:
            params = groups
        opt = (
            self.optimizer_factory(params=params)
            if self.optimizer_factory
            else torch.optim.AdamW(params, lr=1e-4)
        )
        if not self.warmup_steps and self.decay == "none":
            return opt
        warm, total, floor, decay = self.warmup_steps, self.total_steps, self.min_lr_ratio, self.decay

        def factor(step: int) -> float:
            if warm and step < warm:
                return (step + 1) / warm
            if decay == "cosine" and total > warm:
                p = min(1.0, (step - warm) / max(1, total - warm))
                return floor + (1 - floor) * 0.5 * (1 + math.cos(math.pi * p))
            return 1.0

        sched = torch.optim.lr_scheduler.LambdaLR(opt, factor)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}


def all_finite(batch: Any, loss: Tensor) -> Tensor:
    """0-d bool tensor on the loss' device: the loss and every float tensor of the (nested)
    batch are finite. Computed without reading anything back to the host."""
    flags = [torch.isfinite(loss).all()]

    def visit(x: Any) -> None:
        if isinstance(x, Tensor):
            if x.is_floating_point():
                flags.append(torch.isfinite(x).all().to(loss.device))
        elif isinstance(x, Mapping):
            for v in x.values():
                visit(v)
        elif isinstance(x, (list, tuple)):
            for v in x:
                visit(v)

    visit(batch)
    return torch.stack(flags).all()


def _batch_size(batch: Any) -> int:
    if isinstance(batch, Mapping):
        if "motion" in batch and isinstance(batch["motion"], Tensor):
            return int(batch["motion"].shape[0])
        return sum(_batch_size(v) for v in batch.values() if isinstance(v, Mapping)) or 1
    return 1


def augment_audio(audio: Tensor, dropout: float, gaussian_prob: float) -> tuple[Tensor, bool]:
    """The paper's backbone augmentation for one mini-batch of audio (B, T, A).

    With probability ``gaussian_prob`` the whole batch is replaced by N(0, I) noise (returns
    ``True``); otherwise each sample is zeroed with probability ``dropout``.
    """
    if gaussian_prob > 0 and float(torch.rand(())) < gaussian_prob:
        return torch.randn_like(audio), True
    if dropout > 0:
        keep = (torch.rand(audio.shape[0], 1, 1, device=audio.device) >= dropout).to(audio.dtype)
        audio = audio * keep
    return audio, False


FLOW_LOSS_KEYS = (
    "smooth_weight",
    "smooth_space",
    "time_sampling",
    "time_loc",
    "time_scale",
    "time_uniform_mix",
    "boundary_weight",
    "boundary_frames",
)


def flow_loss_options(opts: Mapping[str, Any] | None) -> dict[str, Any]:
    """Validated ``flow_loss`` options of a flow-matching stage (extra :func:`cfm_loss` arguments:
    the smoothness term and the flow-time distribution); unknown keys raise ConfigError."""
    out = dict(opts or {})
    bad = sorted(set(out) - set(FLOW_LOSS_KEYS))
    if bad:
        raise ConfigError(f"flow_loss: unknown options {bad}; known: {list(FLOW_LOSS_KEYS)}")
    if float(out.get("smooth_weight", 0.0)) < 0:
        raise ConfigError(f"flow_loss.smooth_weight must be >= 0, got {out['smooth_weight']}")
    if out.get("smooth_space", "x1") not in SMOOTH_SPACES:
        raise ConfigError(
            f"flow_loss.smooth_space must be one of {SMOOTH_SPACES}, got {out['smooth_space']!r}"
        )
    if out.get("time_sampling", "uniform") not in TIME_SAMPLINGS:
        raise ConfigError(
            f"flow_loss.time_sampling must be one of {TIME_SAMPLINGS}, got {out['time_sampling']!r}"
        )
    for k in ("smooth_weight", "time_loc", "time_scale", "time_uniform_mix", "boundary_weight"):
        if k in out:
            out[k] = float(out[k])
    if "boundary_frames" in out:
        out["boundary_frames"] = int(out["boundary_frames"])
    if out.get("boundary_weight", 0.0) < 0 or out.get("boundary_frames", 0) < 0:
        raise ConfigError("flow_loss.boundary_weight and boundary_frames must be >= 0")
    return out


class BackboneModule(ProactModule):
    """Audio -> motion CFM (stage ``backbone``); batches: motion (B,W,D), audio (B,W,362), prefix_len (B,)."""

    stage = "backbone"

    def __init__(
        self,
        net: torch.nn.Module,
        audio_dropout: float = 0.0,
        gaussian_audio_prob: float = 0.0,
        clamp: str = "clean",
        flow_loss: Mapping[str, Any] | None = None,
        **kw: Any,
    ) -> None:
        super().__init__(net, **kw)
        if not (0 <= audio_dropout < 1 and 0 <= gaussian_audio_prob < 1):
            raise ConfigError("audio_dropout and gaussian_audio_prob must be in [0, 1)")
        self.audio_dropout, self.gaussian_audio_prob, self.clamp = audio_dropout, gaussian_audio_prob, clamp
        self.flow_loss = flow_loss_options(flow_loss)

    def compute_loss(self, batch, generator=None, dataloader_idx=0):
        audio = batch["audio"]
        extra = {}
        if self.training:
            audio, noise = augment_audio(audio, self.audio_dropout, self.gaussian_audio_prob)
            extra["gaussian_audio"] = torch.tensor(float(noise))
        loss, terms = cfm_loss(
            self.net,
            batch["motion"],
            audio,
            prefix_len=batch.get("prefix_len"),
            clamp=self.clamp,
            generator=generator,
            return_terms=True,
            **self.flow_loss,
        )
        return loss, {**extra, **terms}

    def sample_condition(self, batch, n):
        return (batch["audio"][:n],), {}


class _TextCache:
    """Frozen text encoder + a per-caption feature cache (captions repeat across epochs).

    Kept outside the module's parameters on purpose: the encoder is frozen and large, so it
    must not be saved in every checkpoint.
    """

    def __init__(self, encoder: Any) -> None:
        self.encoder = encoder
        self.cache: dict[str, tuple[Tensor, Tensor]] = {}

    @property
    def dim(self) -> int:
        return int(self.encoder.dim)

    @torch.no_grad()
    def __call__(self, captions: list[str], device: torch.device) -> tuple[Tensor, Tensor]:
        """captions (B,) -> feats (B, L, E) float32, mask (B, L) bool (True = real token)."""
        todo = sorted({c for c in captions if c not in self.cache})
        if todo:
            feats, mask = self.encoder.encode(todo)
            for i, c in enumerate(todo):
                n = int(mask[i].sum())
                self.cache[c] = (feats[i, :n].float().cpu(), mask[i, :n].bool().cpu())
        L_max = max(self.cache[c][0].shape[0] for c in captions)
        E = self.cache[captions[0]][0].shape[-1]
        out = torch.zeros(len(captions), L_max, E)
        msk = torch.zeros(len(captions), L_max, dtype=torch.bool)
        for i, c in enumerate(captions):
            f, m = self.cache[c]
            out[i, : f.shape[0]] = f
            msk[i, : m.shape[0]] = m
        return out.to(device), msk.to(device)


def _uniform(shape: tuple[int, ...], generator: torch.Generator | None, device: torch.device) -> Tensor:
    """U[0, 1) draws on ``device``, taken from ``generator`` on whatever device it lives."""
    dev = generator.device if generator is not None else device
    return torch.rand(shape, generator=generator, device=dev).to(device)


def drop_tokens(mask: Tensor, p: float, generator: torch.Generator | None = None) -> Tensor:
    """Mask (B, L) with each real token after the first hidden with probability ``p``.

    The first token (the encoder's [CLS]/start token) always stays, so no caption loses
    every token."""
    keep = _uniform(tuple(mask.shape), generator, mask.device) >= p
    keep[:, 0] = True
    return mask & keep


class _TextRecipe:
    """What the text-motion loss does with a caption batch, shared by stages ``controlnet`` and
    ``joint`` so the ablation trains its text task exactly as the ControlNet does."""

    def __init__(
        self,
        net: torch.nn.Module,
        caption_dropout: float,
        token_dropout: float,
        text_aux_weight: float,
        text_cls_weight: float = 0.0,
        model_guidance: tuple[float, float] = (1.0, 1.0),
    ) -> None:
        if not 0.0 <= caption_dropout < 1.0:
            raise ConfigError(f"caption_dropout must be in [0, 1), got {caption_dropout}")
        if not 0.0 <= token_dropout < 1.0:
            raise ConfigError(f"token_dropout must be in [0, 1), got {token_dropout}")
        if text_aux_weight < 0 or (text_aux_weight > 0 and getattr(net, "text_aux_head", None) is None):
            raise ConfigError(
                f"text_aux_weight must be >= 0 and needs a net built with text_aux=True "
                f"(got {text_aux_weight})"
            )
        # the empty caption in a fraction of training samples: the branch also learns the text
        # corpus without a caption, which classifier-free guidance needs at inference
        self.caption_dropout = float(caption_dropout)
        # word dropout on the frozen encoder's token features: a caption's gesture must be
        # readable from any large subset of its words, not from one train wording
        self.token_dropout = float(token_dropout)
        self.text_aux_weight = float(text_aux_weight)
        if text_cls_weight < 0 or (text_cls_weight > 0 and getattr(net, "text_cls_head", None) is None):
            raise ConfigError(
                f"text_cls_weight must be >= 0 and needs a net built with text_labels (got {text_cls_weight})"
            )
        self.text_cls_weight = float(text_cls_weight)
        # (w, until): the branch learns the caption-guided field at scale w (1 = off)
        self.model_guidance = check_model_guidance(*model_guidance)
        if self.model_guidance[0] > 1.0 and self.caption_dropout == 0.0:
            raise ConfigError(
                "model_guidance > 1 needs caption_dropout > 0 (it reads the null caption's velocity)"
            )

    def loss(
        self,
        module: ProactModule,
        cache: _TextCache,
        b: Mapping[str, Any],
        audio: Tensor,
        clamp: str,
        flow_loss: Mapping[str, Any],
        generator: torch.Generator | None,
    ) -> tuple[Tensor, dict[str, Tensor]]:
        net, x1 = module.net, b["motion"]
        captions = list(b["caption"])
        if module.training and self.caption_dropout > 0:
            drop = _uniform((len(captions),), generator, torch.device("cpu")) < self.caption_dropout
            captions = [NULL_CAPTION if d else c for c, d in zip(captions, drop.tolist(), strict=True)]
        text, mask = cache(captions, x1.device)
        if module.training and self.token_dropout > 0:
            mask = drop_tokens(mask, self.token_dropout, generator)
        extra: dict[str, Any] = {}
        if module.training and self.model_guidance[0] > 1.0:
            null_text, null_mask = cache([NULL_CAPTION] * len(captions), x1.device)
            kept = torch.tensor([c != NULL_CAPTION for c in captions], device=x1.device)
            null = {"text": null_text, "text_mask": null_mask}
            extra["target_shift"] = model_guidance_shift(net, (audio,), null, kept, *self.model_guidance)
        loss, terms = cfm_loss(
            net,
            x1,
            audio,
            prefix_len=b.get("prefix_len"),
            clamp=clamp,
            generator=generator,
            text=text,
            text_mask=mask,
            return_terms=True,
            **flow_loss,
            **extra,
        )
        if self.text_aux_weight > 0 or self.text_cls_weight > 0:
            # both heads read the adapter's features: one decoder pass for the two
            feats = net.text.features(text, mask, x1.shape[1])  # type: ignore[union-attr, operator]
            if self.text_aux_weight > 0:
                aux = F.mse_loss(net.text_aux_prediction(feats).float(), x1.float())  # type: ignore[operator]
                terms["text_aux"] = aux.detach()
                loss = loss + self.text_aux_weight * aux
            if self.text_cls_weight > 0:
                cls = self.cls_loss(net, feats, captions, list(b["label"]))
                terms["text_cls"] = cls.detach()
                loss = loss + self.text_cls_weight * cls
        return loss, terms

    @staticmethod
    def cls_loss(net: Any, feats: Tensor, captions: list[str], labels: list[str]) -> Tensor:
        """Cross-entropy of the gesture the text_cls head names from the adapter's features
        (B, T, W) of each caption, against its label; dropped (empty) captions left out."""
        names = net.text_labels
        unknown = sorted({lab for lab in labels if lab not in names})
        if unknown:
            raise DataError(
                None, f"text_cls: labels {unknown} are not among the net's text_labels {list(names)}"
            )
        keep = [i for i, c in enumerate(captions) if c != NULL_CAPTION]
        if not keep:
            return feats.new_zeros((), dtype=torch.float32)
        idx = torch.tensor(keep, device=feats.device)
        y = torch.tensor([names.index(labels[i]) for i in keep], device=feats.device)
        return F.cross_entropy(net.text_cls_logits(feats[idx]).float(), y)


def _noise_audio(batch: Mapping[str, Tensor], audio_dim: int) -> Tensor:
    motion = batch["motion"]
    shape = (motion.shape[0], motion.shape[1], audio_dim)
    return torch.randn(shape, device=motion.device, dtype=motion.dtype)


class ControlNetModule(ProactModule):
    """Stage ``controlnet``: trains the ControlNet copy + text adapter; the base stays frozen.

    Batches: motion (B,W,D), audio (ignored when ``noise_audio``), prefix_len (B,),
    caption list[str].
    """

    stage = "controlnet"

    def __init__(
        self,
        net: torch.nn.Module,
        text_encoder: Any,
        noise_audio: bool = False,
        clamp: str = "clean",
        flow_loss: Mapping[str, Any] | None = None,
        text_lr_scale: float = 1.0,
        caption_dropout: float = 0.0,
        text_aux_weight: float = 0.0,
        token_dropout: float = 0.0,
        text_cls_weight: float = 0.0,
        model_guidance: float = 1.0,
        model_guidance_until: float = 1.0,
        **kw: Any,
    ) -> None:
        super().__init__(net, **kw)
        self.text = _TextCache(text_encoder)
        self.recipe = _TextRecipe(
            net,
            caption_dropout,
            token_dropout,
            text_aux_weight,
            text_cls_weight,
            (model_guidance, model_guidance_until),
        )
        self.noise_audio, self.clamp = bool(noise_audio), clamp
        self.flow_loss = flow_loss_options(flow_loss)
        if text_lr_scale <= 0:
            raise ConfigError(f"text_lr_scale must be > 0, got {text_lr_scale}")
        self.text_lr_scale = float(text_lr_scale)
        base = getattr(net, "base", None)
        if base is None:
            raise ConfigError("ControlNetModule: net has no frozen 'base' (expected a ControlNetDiT)")
        base.requires_grad_(False)
        base.eval()

    def train(self, mode: bool = True):
        super().train(mode)
        self.net.base.eval()  # type: ignore[union-attr]  # frozen: no dropout / norm statistics change
        return self

    def param_groups(self, lr: float) -> list[dict[str, Any]] | None:
        """The text adapter at ``text_lr_scale`` x the learning rate (its signal only exists at
        low flow times), the block copy and links at the base rate."""
        if self.text_lr_scale == 1.0 or not hasattr(self.net, "text"):
            return None
        text_ids = {id(p) for p in self.net.text.parameters()}  # type: ignore[union-attr]
        params = self.trainable_parameters()
        text = [p for p in params if id(p) in text_ids]
        rest = [p for p in params if id(p) not in text_ids]
        return [{"params": rest, "lr": lr}, {"params": text, "lr": lr * self.text_lr_scale}]

    def compute_loss(self, batch, generator=None, dataloader_idx=0):
        audio = _noise_audio(batch, self.net.base.cfg.audio_dim) if self.noise_audio else batch["audio"]
        return self.recipe.loss(self, self.text, batch, audio, self.clamp, self.flow_loss, generator)

    def sample_condition(self, batch, n):
        b = {k: v[:n] for k, v in batch.items()}
        audio = _noise_audio(b, self.net.base.cfg.audio_dim) if self.noise_audio else b["audio"]
        text, mask = self.text(list(b["caption"]), b["motion"].device)
        return (audio,), {"text": text, "text_mask": mask}


class JointModule(ProactModule):
    """Stage ``joint`` (ablation baseline): one model, audio-motion + text-motion, nothing frozen.

    Training batches are ``{"audio": <audio-motion batch>, "text": <text-motion batch>}``
    (see :class:`proact.training.data.JointDataModule`); validation runs the two
    corpora as two dataloaders (``val/loss_audio``, ``val/loss_text``; ``val/loss`` is their
    mean, logged at the end of each validation).
    """

    stage = "joint"

    def __init__(
        self,
        net: torch.nn.Module,
        text_encoder: Any,
        audio_dropout: float = 0.0,
        gaussian_audio_prob: float = 0.0,
        text_weight: float = 1.0,
        clamp: str = "clean",
        flow_loss: Mapping[str, Any] | None = None,
        text_flow_loss: Mapping[str, Any] | None = None,
        caption_dropout: float = 0.0,
        token_dropout: float = 0.0,
        text_aux_weight: float = 0.0,
        text_cls_weight: float = 0.0,
        **kw: Any,
    ) -> None:
        super().__init__(net, **kw)
        self.flow_loss = flow_loss_options(flow_loss)
        # the text task's own loss options (the ControlNet recipe's), default: flow_loss
        self.text_flow_loss = (
            flow_loss_options(text_flow_loss) if text_flow_loss is not None else self.flow_loss
        )
        self.recipe = _TextRecipe(net, caption_dropout, token_dropout, text_aux_weight, text_cls_weight)
        self.text = _TextCache(text_encoder)
        self.audio_dropout, self.gaussian_audio_prob = audio_dropout, gaussian_audio_prob
        self.text_weight, self.clamp = float(text_weight), clamp

    def _audio_loss(self, b, generator):
        audio = b["audio"]
        if self.training:
            audio, _ = augment_audio(audio, self.audio_dropout, self.gaussian_audio_prob)
        return cfm_loss(
            self.net,
            b["motion"],
            audio,
            prefix_len=b.get("prefix_len"),
            clamp=self.clamp,
            generator=generator,
            text=None,
            text_mask=None,
            **self.flow_loss,
        )

    def _text_loss(self, b, generator):
        audio = _noise_audio(b, self.net.base.cfg.audio_dim)
        return self.recipe.loss(self, self.text, b, audio, self.clamp, self.text_flow_loss, generator)

    def compute_loss(self, batch, generator=None, dataloader_idx=0):
        if "audio" in batch and isinstance(batch["audio"], Mapping):  # training: both corpora
            la = self._audio_loss(batch["audio"], generator)
            lt, terms = self._text_loss(batch["text"], generator)
            extra = {"loss_audio": la.detach(), "loss_text": lt.detach()}
            if "text_aux" in terms:
                extra["text_aux"] = terms["text_aux"]
            return la + self.text_weight * lt, extra
        if dataloader_idx == 0:
            return self._audio_loss(batch, generator), {}
        return self._text_loss(batch, generator)[0], {}

    def sample_condition(self, batch, n):
        b = {k: v[:n] for k, v in batch.items()}
        if "caption" in b:
            text, mask = self.text(list(b["caption"]), b["motion"].device)
            return (_noise_audio(b, self.net.base.cfg.audio_dim),), {"text": text, "text_mask": mask}
        return (b["audio"],), {"text": None, "text_mask": None}

    def val_loss_name(self, dataloader_idx: int) -> str:
        return "val/loss_audio" if dataloader_idx == 0 else "val/loss_text"

    def on_validation_epoch_end(self) -> None:
        m = self.trainer.callback_metrics
        if "val/loss_audio" in m and "val/loss_text" in m:
            self.log("val/loss", (m["val/loss_audio"] + m["val/loss_text"]) / 2)


class DiffusionModule(ProactModule):
    """Stage ``diffusion``: DDPM loss on the DiT (the DDIM speed/quality baseline).

    ``net`` is the DiT; schedule, parameterisation and sampler are
    :mod:`proact.motion.diffusion`'s. Samples (renders) use DDIM with ``sample_steps``.
    """

    stage = "diffusion"

    def __init__(
        self,
        net: torch.nn.Module,
        *,
        num_timesteps: int,
        schedule: str,
        prediction: str,
        audio_dropout: float = 0.0,
        gaussian_audio_prob: float = 0.0,
        **kw: Any,
    ) -> None:
        super().__init__(net, **kw)
        self.num_timesteps, self.schedule, self.prediction = int(num_timesteps), schedule, prediction
        self.audio_dropout, self.gaussian_audio_prob = audio_dropout, gaussian_audio_prob

    def compute_loss(self, batch, generator=None, dataloader_idx=0):
        audio = batch["audio"]
        if self.training:
            audio, _ = augment_audio(audio, self.audio_dropout, self.gaussian_audio_prob)
        loss = ddpm_loss(
            self.net,
            batch["motion"],
            audio,
            prefix_len=batch.get("prefix_len"),
            num_timesteps=self.num_timesteps,
            schedule=self.schedule,
            prediction=self.prediction,
            generator=generator,
        )
        return loss, {}

    def export_extra(self) -> dict:
        return {
            "diffusion": {
                "num_timesteps": self.num_timesteps,
                "schedule": self.schedule,
                "prediction": self.prediction,
            }
        }

    def sample_condition(self, batch, n):
        return (batch["audio"][:n],), {}

    @torch.no_grad()
    def sample(self, batch: Any, n: int = 2, steps: int = 20, seed: int = 0) -> Tensor:
        (audio,), _ = self.sample_condition(batch, n)
        motion = batch["motion"][:n]
        gen = torch.Generator(device=motion.device).manual_seed(seed)
        xT = torch.randn(motion.shape, generator=gen, device=motion.device, dtype=motion.dtype)
        fn = self.net.velocity_fn(audio)  # type: ignore[operator]  # the same cached-audio closure (eps/v)
        return ddim_sample(
            fn,
            xT,
            steps=min(steps, self.num_timesteps),
            num_timesteps=self.num_timesteps,
            schedule=self.schedule,
            prediction=self.prediction,
        )
