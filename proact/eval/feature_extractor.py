"""The FGD feature extractor: a windowed convolutional motion autoencoder per motion format.

Architecture (documented because FGD values are only comparable under the same extractor),
in the spirit of Yoon et al. 2020's embedding net, over normalised motion windows
``(B, W, D)`` with W = 60 frames (2 s, the training window of the generator):

    encoder  Conv1d(D, 128, k3) LReLU -> Conv1d(128, 128, k4, s2) BN LReLU
             -> Conv1d(128, 64, k3) BN LReLU -> Conv1d(64, 32, k3, s2) -> flatten -> Linear(-> 32)
    decoder  Linear(32 -> 32 x W/4) -> ConvT(32, 64, k4, s2) BN LReLU -> ConvT(64, 128, k4, s2)
             BN LReLU -> Conv1d(128, D, k3)

trained as a plain autoencoder with L1 pose + L1 velocity reconstruction; the 32-d latent
of each window is one FGD sample (``python -m proact.train stage=fgd_ae data=...``).

Reference constants: Yoon et al. 2020 (``ai4r/Gesture-Generation-from-Trimodal-Context``
``scripts/model/embedding_net.py``) encode 34-frame windows into a 32-d latent; EMAGE
(``PantoMatrix`` ``emage_evaltools/mertic.py``) uses a 240-d latent per latent frame of its
skeleton-aware conv VAE. With a 32-d latent the Frechet distance needs N >> 32 windows: two
sets of N windows drawn from one distribution are about d^2 / (2N) apart (measured for
d = 32 and N(0, I): 32 at N = 16, 2.9 at N = 200, mean of 20 draws), which is why every Table 2 row reports N, d and the
GT-vs-GT floor at the same N (:func:`proact.eval.metrics.fgd_trust`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import Tensor, nn

from proact.errors import ConfigError


@dataclass
class AEConfig:
    motion_dim: int
    window: int = 60
    latent: int = 32
    hidden: int = 128

    def to_dict(self) -> dict:
        return asdict(self)


AE_PRESETS = {"ae32": {"latent": 32, "hidden": 128}, "tiny": {"latent": 8, "hidden": 16}}


class MotionAutoencoder(nn.Module):
    """``encode(x (B, W, D)) -> (B, latent)``; ``forward(x) -> reconstruction (B, W, D)``."""

    def __init__(self, cfg: AEConfig) -> None:
        super().__init__()
        if cfg.window % 4:
            raise ConfigError(f"FGD autoencoder window must be a multiple of 4, got {cfg.window}")
        self.cfg = cfg
        h, d, w4 = cfg.hidden, cfg.motion_dim, cfg.window // 4
        act = nn.LeakyReLU(0.2)
        self.enc = nn.Sequential(
            nn.Conv1d(d, h, 3, padding=1),
            act,
            nn.Conv1d(h, h, 4, stride=2, padding=1),
            nn.BatchNorm1d(h),
            act,
            nn.Conv1d(h, h // 2, 3, padding=1),
            nn.BatchNorm1d(h // 2),
            act,
            nn.Conv1d(h // 2, 32, 4, stride=2, padding=1),
        )
        self.to_latent = nn.Linear(32 * w4, cfg.latent)
        self.from_latent = nn.Linear(cfg.latent, 32 * w4)
        self.dec = nn.Sequential(
            nn.ConvTranspose1d(32, h // 2, 4, stride=2, padding=1),
            nn.BatchNorm1d(h // 2),
            act,
            nn.ConvTranspose1d(h // 2, h, 4, stride=2, padding=1),
            nn.BatchNorm1d(h),
            act,
            nn.Conv1d(h, d, 3, padding=1),
        )

    def encode(self, x: Tensor) -> Tensor:
        b = x.shape[0]
        z = self.enc(x.transpose(1, 2))  # (B, 32, W/4)
        return self.to_latent(z.reshape(b, -1))

    def decode(self, z: Tensor) -> Tensor:
        h = self.from_latent(z).reshape(z.shape[0], 32, self.cfg.window // 4)
        return self.dec(h).transpose(1, 2)

    def forward(self, x: Tensor) -> Tensor:
        return self.decode(self.encode(x))


def ae_loss(model: MotionAutoencoder, x: Tensor) -> tuple[Tensor, dict[str, Tensor]]:
    """L1 pose + L1 velocity reconstruction of ``x (B, W, D)``."""
    rec = model(x)
    pose = (rec - x).abs().mean()
    vel = ((rec[:, 1:] - rec[:, :-1]) - (x[:, 1:] - x[:, :-1])).abs().mean()
    return pose + vel, {"l1_pose": pose.detach(), "l1_vel": vel.detach()}


def build_ae(
    preset: str, motion_dim: int, window: int = 60, options: dict | None = None
) -> MotionAutoencoder:
    if preset not in AE_PRESETS:
        raise ConfigError(f"unknown FGD autoencoder preset {preset!r}; known: {', '.join(AE_PRESETS)}")
    kw = dict(AE_PRESETS[preset]) | dict(options or {})
    return MotionAutoencoder(AEConfig(motion_dim=int(motion_dim), window=int(window), **kw))


def windows(motion: np.ndarray, window: int, hop: int | None = None) -> np.ndarray:
    """Cut ``(N, T, D)`` sequences into ``(M, window, D)`` windows (non-overlapping by default)."""
    x = np.asarray(motion, dtype=np.float32)
    if x.ndim == 2:
        x = x[None]
    hop = hop or window
    starts = range(0, x.shape[1] - window + 1, hop)
    out = [x[:, s : s + window] for s in starts]
    if not out:
        raise ConfigError(f"sequences of {x.shape[1]} frames are shorter than the FGD window {window}")
    return np.concatenate(out, axis=0)


@torch.no_grad()
def fgd_features(model: MotionAutoencoder, motion_norm: np.ndarray, batch: int = 256) -> np.ndarray:
    """Latent features ``(M, latent)`` of normalised motion ``(N, T, D)`` (one per window)."""
    model.eval()
    w = windows(motion_norm, model.cfg.window)
    feats = [model.encode(torch.from_numpy(w[i : i + batch])).numpy() for i in range(0, len(w), batch)]
    return np.concatenate(feats, axis=0)
