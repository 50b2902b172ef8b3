"""Training stages for the evaluation models (``python -m proact.train stage=fgd_ae|retrieval``).

Thin LightningModules on the shared :class:`~proact.training.modules.ProactModule`
plumbing (optimiser, finite checks, ``model.pt`` export), with the networks of
:mod:`proact.eval.feature_extractor` and :mod:`proact.eval.retrieval` injected from config.
"""

from __future__ import annotations

from typing import Any

import torch

from proact.training.modules import ProactModule, _TextCache


class FGDAutoencoderModule(ProactModule):
    """Stage ``fgd_ae``: plain autoencoder on motion windows (audio is ignored)."""

    stage = "fgd_ae"

    def compute_loss(self, batch, generator=None, dataloader_idx=0):
        from proact.eval.feature_extractor import ae_loss

        return ae_loss(self.net, batch["motion"])


class RetrievalModule(ProactModule):
    """Stage ``retrieval``: contrastive text-motion model on captioned clips."""

    stage = "retrieval"

    def __init__(self, net: torch.nn.Module, text_encoder: Any, **kw: Any) -> None:
        super().__init__(net, **kw)
        self.text = _TextCache(text_encoder)

    def compute_loss(self, batch, generator=None, dataloader_idx=0):
        from proact.eval.retrieval import info_nce

        feats, mask = self.text(list(batch["caption"]), batch["motion"].device)
        m = self.net.encode_motion(batch["motion"])
        t = self.net.encode_text(feats, mask)
        loss = info_nce(m, t, self.net.cfg.temperature, labels=list(batch.get("label") or []) or None)
        with torch.no_grad():
            top1 = ((m @ t.T).argmax(1) == torch.arange(len(m), device=m.device)).float().mean()
        return loss, {"batch_top1": top1}
