"""Offline controllability metric: a contrastive text-motion retrieval model (TMR-style).

A motion encoder (linear input, 2 Transformer layers, masked mean pool) and a text head on
frozen text-encoder token features (masked mean pool, 2-layer MLP) map clips and captions
to unit vectors in one 256-d space, trained with symmetric InfoNCE at temperature 0.1.
Captions of the same gesture label are not treated as negatives of each other (they are
paraphrases of the same motion), which TMR handles by filtering near-duplicate texts.

Metrics on a test set (T2M protocol): R-precision top-1/2/3 in batches of 32 (each motion
ranks its own caption against 31 others), MM-Dist (mean Euclidean distance of matched
pairs), and gesture accuracy: the label whose captions are nearest to a motion.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from proact.core.constants import TEXT_DIM
from proact.errors import ConfigError


def masked_mean(feats: Tensor, mask: Tensor) -> Tensor:
    """feats (B, L, E), mask (B, L) (True = real token) -> mean over real tokens (B, E)."""
    m = mask.to(feats.dtype).unsqueeze(-1)
    return (feats * m).sum(1) / m.sum(1).clamp(min=1.0)


@dataclass
class RetrievalConfig:
    motion_dim: int
    text_dim: int = TEXT_DIM
    width: int = 256
    layers: int = 2
    heads: int = 4
    embed: int = 256
    max_len: int = 300
    temperature: float = 0.1

    def to_dict(self) -> dict:
        return asdict(self)


RETRIEVAL_PRESETS = {"tmr_small": {}, "tiny": {"width": 32, "layers": 1, "heads": 2, "embed": 32}}


class TextMotionRetrieval(nn.Module):
    def __init__(self, cfg: RetrievalConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.inp = nn.Linear(cfg.motion_dim, cfg.width)
        self.pos = nn.Parameter(torch.zeros(1, cfg.max_len, cfg.width))
        nn.init.normal_(self.pos, std=0.02)
        layer = nn.TransformerEncoderLayer(cfg.width, cfg.heads, 2 * cfg.width, dropout=0.1, batch_first=True)
        self.motion_enc = nn.TransformerEncoder(layer, cfg.layers)
        self.motion_out = nn.Linear(cfg.width, cfg.embed)
        self.text_head = nn.Sequential(
            nn.Linear(cfg.text_dim, cfg.width), nn.GELU(), nn.Linear(cfg.width, cfg.embed)
        )

    def encode_motion(self, x: Tensor) -> Tensor:
        """x (B, T, D) normalised motion -> (B, embed) unit vectors."""
        if x.shape[1] > self.cfg.max_len:
            raise ConfigError(
                f"motion of {x.shape[1]} frames exceeds the retrieval model's max_len {self.cfg.max_len}"
            )
        h = self.motion_enc(self.inp(x) + self.pos[:, : x.shape[1]])
        return F.normalize(self.motion_out(h.mean(1)), dim=-1)

    def encode_text(self, feats: Tensor, mask: Tensor) -> Tensor:
        """feats (B, L, E), mask (B, L) -> (B, embed) unit vectors."""
        return F.normalize(self.text_head(masked_mean(feats, mask)), dim=-1)


def info_nce(
    motion_emb: Tensor, text_emb: Tensor, temperature: float, labels: list[str] | None = None
) -> Tensor:
    """Symmetric InfoNCE; pairs with the same label (other than the diagonal) are ignored."""
    logits = motion_emb @ text_emb.T / temperature
    if labels is not None:
        same = torch.tensor([[a == b and a != "" for b in labels] for a in labels], device=logits.device)
        same.fill_diagonal_(False)
        logits = logits.masked_fill(same, -1e4)
    target = torch.arange(len(logits), device=logits.device)
    return 0.5 * (F.cross_entropy(logits, target) + F.cross_entropy(logits.T, target))


def build_retrieval(preset: str, motion_dim: int, text_dim: int = TEXT_DIM, options: dict | None = None):
    if preset not in RETRIEVAL_PRESETS:
        raise ConfigError(f"unknown retrieval preset {preset!r}; known: {', '.join(RETRIEVAL_PRESETS)}")
    kw = dict(RETRIEVAL_PRESETS[preset]) | dict(options or {})
    return TextMotionRetrieval(RetrievalConfig(motion_dim=int(motion_dim), text_dim=int(text_dim), **kw))


def r_precision(
    motion_emb: np.ndarray,
    text_emb: np.ndarray,
    batch: int = 32,
    top: tuple[int, ...] = (1, 2, 3),
    seed: int = 0,
) -> dict[str, float]:
    """T2M-style R-precision: in shuffled batches of ``batch`` pairs, the fraction of motions
    whose own caption ranks within the top k by Euclidean distance; plus MM-Dist."""
    m, t = np.asarray(motion_emb, np.float64), np.asarray(text_emb, np.float64)
    n = len(m)
    if n < 2:
        raise ConfigError("R-precision needs at least 2 pairs")
    order = np.random.default_rng(seed).permutation(n)
    hits = {k: 0 for k in top}
    count = 0
    for s in range(0, n, batch):
        idx = order[s : s + batch]
        if len(idx) < 2:
            continue
        d = np.linalg.norm(m[idx, None] - t[None, idx], axis=-1)
        rank = (d < np.diag(d)[:, None]).sum(1)  # texts strictly closer than the true one
        for k in top:
            hits[k] += int((rank < k).sum())
        count += len(idx)
    out = {f"top{k}": hits[k] / count for k in top}
    out["mm_dist"] = float(np.linalg.norm(m - t, axis=-1).mean())
    out["batch"] = min(batch, n)
    return out


def gesture_accuracy(
    motion_emb: np.ndarray, requested: list[str], caption_emb: np.ndarray, caption_labels: list[str]
) -> tuple[float, list[str]]:
    """Label of each motion = the label whose captions have the highest mean similarity;
    returns (fraction equal to ``requested``, predicted labels)."""
    labels = sorted(set(caption_labels))
    lab = np.array(caption_labels)
    proto = np.stack([np.asarray(caption_emb)[lab == g].mean(0) for g in labels])
    proto /= np.linalg.norm(proto, axis=1, keepdims=True) + 1e-8
    pred = [labels[i] for i in (np.asarray(motion_emb) @ proto.T).argmax(1)]
    acc = float(np.mean([p == r for p, r in zip(pred, requested, strict=True)])) if requested else math.nan
    return acc, pred


def pooled_text_features(encoder: Any, texts: list[str]) -> Tensor:
    """Mean of a text encoder's token features over real tokens, unit-normalised (N, E)."""
    return F.normalize(masked_mean(*encoder.encode(list(texts))), dim=-1)


def text_probe_accuracy(
    encoder: Any,
    train_texts: list[str],
    train_labels: list[str],
    test_texts: list[str],
    test_labels: list[str],
    weight_decay: float = 1e-3,
    max_iter: int = 200,
) -> dict[str, Any]:
    """How well the text encoder alone separates the labels of unseen captions.

    A multinomial logistic regression on :func:`pooled_text_features`, fitted on the train
    captions (full-batch L-BFGS from zero: deterministic), labels ``test_texts``. No motion
    is involved: it bounds what a generator that sees the text only through this encoder can
    be expected to follow on held-out wording.
    """
    if not train_texts or not test_texts:
        raise ConfigError("text_probe_accuracy: need train and test captions")
    classes = sorted(set(train_labels))
    idx = {c: i for i, c in enumerate(classes)}
    x_tr, x_te = pooled_text_features(encoder, train_texts), pooled_text_features(encoder, test_texts)
    mu, sd = x_tr.mean(0), x_tr.std(0) + 1e-6
    x_tr, x_te = (x_tr - mu) / sd, (x_te - mu) / sd
    y = torch.tensor([idx[c] for c in train_labels])
    w = torch.zeros(x_tr.shape[1], len(classes), requires_grad=True)
    b = torch.zeros(len(classes), requires_grad=True)
    opt = torch.optim.LBFGS([w, b], max_iter=int(max_iter), line_search_fn="strong_wolfe")

    def closure() -> Tensor:
        opt.zero_grad()
        loss = F.cross_entropy(x_tr @ w + b, y) + float(weight_decay) * (w * w).sum()
        loss.backward()
        return loss

    with torch.enable_grad():
        opt.step(closure)
    with torch.no_grad():
        pred = [classes[i] for i in (x_te @ w + b).argmax(1).tolist()]
    acc = float(np.mean([p == t for p, t in zip(pred, test_labels, strict=True)]))
    return {
        "accuracy": acc,
        "predicted_labels": pred,
        "n_train_captions": len(train_texts),
        "n_test_captions": len(test_texts),
        "classes": len(classes),
    }
