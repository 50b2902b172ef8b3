"""Layers of the released architecture, written from the maths of ProActRobot/ProAct-Official
(commit 6b3affcc: src/motion/model/model_for_interaction_7_cfg_mfcc.py and
src/motion/model/module/{attention_block,cnn_block,modules}.py).

Notation: x (B, T, W) motion tokens, c_a / c_u (B, T, W) the agent's and the user's
conditioning (time + state + audio embeddings), LN a LayerNorm, LN0 one without affine
(eps 1e-6).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn


def step_features(steps: Tensor, dim: int) -> Tensor:
    """Integer diffusion steps (B,) -> (B, 2 dim) = [sin(s w_j), cos(s w_j)], w_j = 10^(4 j / dim).

    The release looks these up in a 5000-row table built the same way in float32; computing
    the row directly gives the same values without holding the table (51 MB at dim 1280).
    """
    freqs = 10.0 ** (torch.arange(dim, device=steps.device) * 4.0 / dim)
    table = steps.to(torch.float32)[:, None] * freqs[None, :]
    return torch.cat([torch.sin(table), torch.cos(table)], dim=1)


def sinusoid_table(n: int, dim: int) -> Tensor:
    """(n, dim) absolute positions: PE[p, 2i] = sin(p / 10000^(2i/dim)), PE[p, 2i+1] = cos(.)."""
    pos = torch.arange(n, dtype=torch.float32)[:, None]
    inv = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32) * -(math.log(10000.0) / dim))
    pe = torch.zeros(n, dim)
    pe[:, 0::2] = torch.sin(pos * inv)
    pe[:, 1::2] = torch.cos(pos * inv)
    return pe


def shift_left(scores: Tensor) -> Tensor:
    """Transformer-XL's relative shift of (B, H, T, T) scores, as the release applies it.

    With P' = [0 | P] (a zero column in front, (T, T+1)) read row-major as one vector f,
    out[i, j] = f[T + i T + j]: row i takes P[i, j - i - 1 + ...] shifted by its own index,
    zeros where the shift runs past the start of a row.
    """
    B, H, T, S = scores.shape
    padded = torch.cat([scores.new_zeros(B, H, T, 1), scores], dim=-1)
    return padded.reshape(B, H, -1)[..., T:].reshape(B, H, T, S)


class TimeEmbedding(nn.Module):
    """Diffusion step s -> SiLU(fc2(SiLU(fc1(step_features(s)))))  (B, W)."""

    def __init__(self, dim: int, width: int) -> None:
        super().__init__()
        self.dim = dim
        self.fc1 = nn.Linear(2 * dim, width)
        self.fc2 = nn.Linear(width, width)

    def forward(self, steps: Tensor) -> Tensor:
        h = F.silu(self.fc1(step_features(steps, self.dim).to(self.fc1.weight.dtype)))
        return F.silu(self.fc2(h))


class RelPosSelfAttention(nn.Module):
    """Pre-norm self-attention with Transformer-XL positional scores.

    h = LN(x); q, k, v = h W_q + b_q, h W_k + b_k, h W_v + b_v (heads of d = W / H);
    p = PE[:T] W_p;  s = ((q + u) k^T + shift_left((q + v') p^T)) / sqrt(W)  -- the release
    divides by sqrt(W), not sqrt(d); masked entries (causal: j >= i + causal_diagonal) are set
    to -1e9; out = softmax(s) v W_o + b_o.
    """

    def __init__(self, width: int, heads: int, window: int, causal_diagonal: int | None) -> None:
        super().__init__()
        self.width, self.heads, self.causal_diagonal = width, heads, causal_diagonal
        self.norm = nn.LayerNorm(width)
        self.q, self.k, self.v = (nn.Linear(width, width) for _ in range(3))
        self.pos = nn.Linear(width, width, bias=False)
        self.u_bias = nn.Parameter(torch.zeros(heads, width // heads))
        self.v_bias = nn.Parameter(torch.zeros(heads, width // heads))
        self.out = nn.Linear(width, width)
        self.pe: Tensor
        self.register_buffer("pe", sinusoid_table(window, width), persistent=False)

    def positions(self, frames: int) -> Tensor:
        """p = PE[:T] W_p as (H, d, T): it depends on T and the weights only, so a sampler
        computes it once per window (:mod:`proact.motion.official.fast`)."""
        d = self.width // self.heads
        return self.pos(self.pe[:frames]).view(frames, self.heads, d).permute(1, 2, 0)

    def banned(self, frames: int, device: torch.device) -> Tensor | None:
        """(T, T) True where the causal mask hides a key (j >= i + causal_diagonal), or None."""
        if self.causal_diagonal is None:
            return None
        return torch.ones(frames, frames, dtype=torch.bool, device=device).triu(self.causal_diagonal)

    def forward(self, x: Tensor, p: Tensor | None = None, banned: Tensor | None = None) -> Tensor:
        """``p`` / ``banned``: :meth:`positions` / :meth:`banned` of this T, when precomputed."""
        B, T, W = x.shape
        H, d = self.heads, W // self.heads
        h = self.norm(x)
        q = self.q(h).view(B, T, H, d)
        k = self.k(h).view(B, T, H, d).transpose(1, 2)
        v = self.v(h).view(B, T, H, d).transpose(1, 2)
        p = self.positions(T) if p is None else p  # (H, d, T)
        content = (q + self.u_bias).transpose(1, 2) @ k.transpose(2, 3)
        position = shift_left((q + self.v_bias).transpose(1, 2) @ p)
        s = (content + position) / math.sqrt(W)
        if self.causal_diagonal is not None:
            s = s.masked_fill(self.banned(T, x.device) if banned is None else banned, -1e9)
        a = torch.softmax(s, dim=-1) @ v
        return self.out(a.transpose(1, 2).reshape(B, T, W))


class ConvModule(nn.Module):
    """Conformer convolution: LN -> pointwise W->2W -> GLU -> depthwise k (replicate padding,
    no bias) -> BatchNorm (running statistics at inference) -> SiLU -> pointwise W->W."""

    def __init__(self, width: int, kernel: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(width)
        self.expand = nn.Linear(width, 2 * width)
        self.depthwise = nn.Conv1d(
            width,
            width,
            kernel,
            padding=(kernel - 1) // 2,
            groups=width,
            bias=False,
            padding_mode="replicate",
        )
        self.bn = nn.BatchNorm1d(width)
        self.project = nn.Linear(width, width)

    def forward(self, x: Tensor) -> Tensor:
        h = F.glu(self.expand(self.norm(x)), dim=-1)
        h = F.silu(self.bn(self.depthwise(h.transpose(1, 2)))).transpose(1, 2)
        return self.project(h)


class ConformerBlock(nn.Module):
    """One block with AdaLN conditioning on concat(c_a, c_u):

    (sh1, sc1, g1, sh2, sc2, g2) = Linear(LN(SiLU([c_a, c_u])));  h = LN0(x)(1 + sc1) + sh1;
    a = h + Attn(h);  x = x + g1 (a + Conv(a));  x = x + g2 MLP(LN0(x)(1 + sc2) + sh2),
    MLP = fc2(GELU_tanh(fc1)).
    """

    def __init__(
        self,
        width: int,
        heads: int,
        window: int,
        mlp_ratio: float,
        conv_kernel: int,
        causal_diagonal: int | None,
    ) -> None:
        super().__init__()
        self.width = width
        self.mod_norm = nn.LayerNorm(2 * width)
        self.mod = nn.Linear(2 * width, 6 * width)
        self.attn = RelPosSelfAttention(width, heads, window, causal_diagonal)
        self.conv = ConvModule(width, conv_kernel)
        hidden = int(width * mlp_ratio)
        self.fc1 = nn.Linear(width, hidden)
        self.fc2 = nn.Linear(hidden, width)

    def modulation(self, c_agent: Tensor, c_user: Tensor) -> Tensor:
        """(B, T, 6W) = Linear(LN(SiLU([c_a, c_u]))): independent of x, so of the solver state."""
        return self.mod(self.mod_norm(F.silu(torch.cat([c_agent, c_user], dim=-1))))

    def forward(self, x: Tensor, c_agent: Tensor, c_user: Tensor) -> Tensor:
        return self.modulated(x, self.modulation(c_agent, c_user))

    def modulated(
        self, x: Tensor, mod: Tensor, p: Tensor | None = None, banned: Tensor | None = None
    ) -> Tensor:
        """The block on x given its :meth:`modulation` (and, optionally, the attention's
        precomputed positions and mask)."""
        W = self.width
        sh1, sc1, g1, sh2, sc2, g2 = mod.chunk(6, dim=-1)
        h = F.layer_norm(x, (W,), eps=1e-6) * (1 + sc1) + sh1
        a = h + self.attn(h, p, banned)
        x = x + g1 * (a + self.conv(a))
        h = F.layer_norm(x, (W,), eps=1e-6) * (1 + sc2) + sh2
        return x + g2 * self.fc2(F.gelu(self.fc1(h), approximate="tanh"))


class FinalLayer(nn.Module):
    """(shift, scale) = Linear(SiLU(c_a)); out = Linear_W->D(LN0(x)(1 + scale) + shift)."""

    def __init__(self, width: int, motion_dim: int) -> None:
        super().__init__()
        self.width = width
        self.mod = nn.Linear(width, 2 * width)
        self.out = nn.Linear(width, motion_dim)

    def forward(self, x: Tensor, c_agent: Tensor) -> Tensor:
        shift, scale = self.mod(F.silu(c_agent)).chunk(2, dim=-1)
        return self.out(F.layer_norm(x, (self.width,), eps=1e-6) * (1 + scale) + shift)


class TextTimeEncoder(nn.Module):
    """Caption tokens (B, L, E) -> per-frame text context (B, T, W):

    m = LN(GELU(Linear(tokens))) + P_tok[:L];  out = gain * Decoder(Q_time[:T], m), a
    pre-norm ``nn.TransformerDecoder`` (GELU, ff = ff_mult W, no final norm) whose memory
    mask hides all-zero tokens (sum |token| < 1e-12, the release's padding rule).
    """

    def __init__(
        self,
        text_dim: int,
        width: int,
        layers: int,
        heads: int,
        ff_mult: float,
        text_length: int,
        time_len: int,
    ) -> None:
        super().__init__()
        self.proj = nn.Linear(text_dim, width)
        self.proj_norm = nn.LayerNorm(width)
        self.token_pos = nn.Embedding(text_length, width)
        self.time_queries = nn.Embedding(time_len, width)
        layer = nn.TransformerDecoderLayer(
            width,
            heads,
            dim_feedforward=int(width * ff_mult),
            dropout=0.0,
            activation="gelu",
            batch_first=True,
            norm_first=True,
        )
        self.decoder = nn.TransformerDecoder(layer, num_layers=layers)
        self.gain = nn.Parameter(torch.tensor(1.0))

    def forward(self, tokens: Tensor, frames: int) -> Tensor:
        B, L, _ = tokens.shape
        mem = self.proj_norm(F.gelu(self.proj(tokens))) + self.token_pos.weight[:L][None]
        pad = tokens.abs().sum(dim=-1) < 1e-12
        q = self.time_queries.weight[:frames][None].expand(B, frames, -1)
        return self.gain * self.decoder(q, mem, memory_key_padding_mask=pad)
