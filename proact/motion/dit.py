"""DiT velocity estimator with AdaLN-Zero and per-frame dyadic audio conditioning.

The network maps noisy motion ``x (B, T, D)`` at flow time ``t`` (1 = clean data, 0 = noise)
plus per-frame audio ``(B, T, audio_dim)`` (agent || user features) to a velocity
``(B, T, D)``.

Conditioning, following the paper's "audio features and flow-time embedding are concatenated
and injected through AdaLN-Zero": the modulation of every block is
``Linear(SiLU(concat(time_emb, audio_emb_frame)))``. Because SiLU is element-wise, that
linear splits exactly into a time part and an audio part. The audio part depends only on the
chunk's audio, so :meth:`DiT.prepare` computes it once per chunk for all blocks and the final
layer in one matmul; per solver step only the small time part is added. The result is
bit-for-bit the same model as the textbook formulation, just evaluated in a cheaper order.

Per-frame flow time: frames ``< prefix_len`` are treated as clean (time 1) so that a clamped
prefix of known frames is flagged to the network (see :mod:`proact.motion.flow`).

Run ``python -m proact.motion.dit`` for each preset's parameter count and FLOPs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from proact.core.constants import AUDIO_DIM, CLIP_LEN, DEFAULT_FLOW_STEPS
from proact.errors import ConfigError


@dataclass
class DiTConfig:
    """Architecture hyper-parameters of :class:`DiT`.

    ``motion_dim`` is the motion vector size D (J*3+6). ``max_len`` bounds the window length
    for learned positional encodings (sinusoidal ones extrapolate, but the check stays).
    """

    motion_dim: int = 75
    audio_dim: int = AUDIO_DIM
    width: int = 256
    depth: int = 4
    heads: int = 4
    mlp_ratio: float = 4.0
    max_len: int = 300
    time_freq_dim: int = 256
    time_scale: float = 1000.0
    pos_encoding: str = "sinusoidal"  # or "learned"
    audio_kernel: int = 5  # temporal context of the audio encoder (frames, odd)
    # the audio encoder's temporal conv: "dense" (W x W x k) or "separable" (a depthwise k-tap
    # filter per channel, then a pointwise W x W mix: k W + W^2 weights instead of k W^2)
    audio_conv: str = "dense"
    dropout: float = 0.0
    # "isolated": clean prefix frames attend only to each other (the noisy frames attend to
    # everything), so the prefix's keys/values are fixed for a whole chunk and computed once;
    # "full": plain bidirectional attention
    prefix_attention: str = "isolated"

    def __post_init__(self) -> None:
        if self.width % self.heads:
            raise ConfigError(f"DiTConfig: width {self.width} is not divisible by heads {self.heads}")
        if self.pos_encoding not in ("sinusoidal", "learned"):
            raise ConfigError(
                f"DiTConfig: pos_encoding must be 'sinusoidal' or 'learned', got {self.pos_encoding!r}"
            )
        if self.prefix_attention not in ("isolated", "full"):
            raise ConfigError(
                f"DiTConfig: prefix_attention must be 'isolated' or 'full', got {self.prefix_attention!r}"
            )
        if self.audio_conv not in ("dense", "separable"):
            raise ConfigError(
                f"DiTConfig: audio_conv must be 'dense' or 'separable', got {self.audio_conv!r}"
            )
        if self.audio_kernel < 1 or self.audio_kernel % 2 == 0:
            raise ConfigError(
                f"DiTConfig: audio_kernel must be a positive odd number, got {self.audio_kernel}"
            )
        for name in ("motion_dim", "audio_dim", "width", "depth", "heads", "max_len"):
            if int(getattr(self, name)) <= 0:
                raise ConfigError(f"DiTConfig: {name} must be positive, got {getattr(self, name)}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DiTConfig:
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ConfigError(f"DiTConfig: unknown fields {sorted(unknown)}")
        return cls(**d)


# Presets fix the architecture; motion_dim/audio_dim come from the data.
# "small": 4 x 128 is sized for a laptop-class CPU core: a solver step runs 30 new frames, so
# every step streams all block weights through the cache for little arithmetic, and at
# width 256 (12 MB of fp32 block weights) that weight traffic alone took ~2/3 of a 50-step
# chunk's budget on the project's machine; at width 128 the weights stay in L2. It also
# trains ~2.5x faster per step, which bought more steps in the same minutes (lower loss and
# less jitter than 4 x 256 in our runs). See `python -m proact.eval speed suite=generator`
# and `arch={width: 256}` to compare.
# "paper": the size of the authors' released model (ProActRobot/ProAct-Official, commit 6b3affcc,
# configs/inference/controlnet.yaml: 6 Conformer blocks, 8 heads, latent 512, time embedding
# 1280 sin + 1280 cos; 46.56 M parameters, 99.81 M with its text ControlNet). This DiT has no
# Conformer convolution module or relative-position projection (4 W^2 per block there), so
# its MLP is widened to 5.25 W to give the same count: 46.7 M here (+0.3 %), 100.4 M with
# `model=controlnet_paper` (+0.5 %); see tests/motion/test_dit.py for the closed-form count.
# "w1280": the paper's text read as width 1280 (6 x 1280, 8 heads, MLP 4: 255 M), the
# `paper` preset before issue 28, kept for comparison.
PRESETS: dict[str, dict[str, Any]] = {
    "tiny": dict(width=64, depth=2, heads=2, mlp_ratio=2.0),
    "small": dict(width=128, depth=4, heads=4, mlp_ratio=4.0),
    "paper": dict(width=512, depth=6, heads=8, mlp_ratio=5.25, time_freq_dim=2560, audio_kernel=7),
    "w1280": dict(width=1280, depth=6, heads=8, mlp_ratio=4.0),
}


def preset_config(name: str, motion_dim: int, audio_dim: int = AUDIO_DIM, **overrides: Any) -> DiTConfig:
    """Build a :class:`DiTConfig` from a named preset plus data dims and overrides."""
    if name not in PRESETS:
        raise ConfigError(f"unknown DiT preset {name!r}; choose one of {sorted(PRESETS)}")
    return DiTConfig(motion_dim=motion_dim, audio_dim=audio_dim, **{**PRESETS[name], **overrides})


def timestep_features(t: Tensor, dim: int, scale: float, max_period: float = 10_000.0) -> Tensor:
    """Sinusoidal features of flow time. t (...,) in [0, 1] -> (..., dim)."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, device=t.device, dtype=torch.float32) / half)
    args = (t.float() * scale)[..., None] * freqs
    emb = torch.cat([torch.cos(args), torch.sin(args)], dim=-1)
    if dim % 2:
        emb = F.pad(emb, (0, 1))
    return emb


def sinusoidal_positions(n: int, dim: int) -> Tensor:
    """(n, dim) fixed positional table."""
    pos = torch.arange(n, dtype=torch.float32)[:, None]
    div = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32) * (-math.log(10_000.0) / dim))
    pe = torch.zeros(n, dim)
    pe[:, 0::2] = torch.sin(pos * div)
    pe[:, 1::2] = torch.cos(pos * div)[:, : dim // 2]
    return pe


class AudioEncoder(nn.Module):
    """Per-frame audio features (B, T, A) -> embeddings (B, T, W) with temporal context.

    ``h = SiLU(Linear(a))``, ``h = SiLU(conv_k(h))``, ``out = Linear(h)``; ``separable`` makes
    ``conv_k`` a depthwise k-tap filter followed by a pointwise ``Linear(W, W)``.
    """

    def __init__(self, audio_dim: int, width: int, kernel: int, separable: bool = False) -> None:
        super().__init__()
        self.inp = nn.Linear(audio_dim, width)
        groups = width if separable else 1
        self.conv = nn.Conv1d(width, width, kernel, padding=kernel // 2, groups=groups)
        self.mix = nn.Linear(width, width) if separable else None
        self.out = nn.Linear(width, width)

    def forward(self, audio: Tensor) -> Tensor:
        h = F.silu(self.inp(audio))
        h = self.conv(h.transpose(1, 2)).transpose(1, 2)
        if self.mix is not None:
            h = self.mix(h)
        return self.out(F.silu(h))


class TimeEmbedder(nn.Module):
    """Flow time (B,) -> (B, W): sinusoidal features, then Linear-SiLU-Linear."""

    def __init__(self, width: int, freq_dim: int, scale: float) -> None:
        super().__init__()
        self.freq_dim, self.scale = freq_dim, scale
        self.mlp = nn.Sequential(nn.Linear(freq_dim, width), nn.SiLU(), nn.Linear(width, width))

    def forward(self, t: Tensor) -> Tensor:
        dtype = next(self.mlp.parameters()).dtype
        return self.mlp(timestep_features(t, self.freq_dim, self.scale).to(dtype))


class DiTBlock(nn.Module):
    """Pre-norm transformer block; LayerNorms without affine, modulated per token.

    The modulation (shift/scale/gate for attention and MLP, 6W per token) is supplied from
    outside, already including the "1 +" of the scales: the owning model keeps every block's
    AdaLN-Zero linear stacked into one matrix so that the per-chunk audio part is one matmul.
    """

    def __init__(self, width: int, heads: int, mlp_ratio: float, dropout: float = 0.0) -> None:
        super().__init__()
        self.width, self.heads = width, heads
        hidden = int(round(width * mlp_ratio))
        self.qkv = nn.Linear(width, 3 * width)
        self.proj = nn.Linear(width, width)
        self.fc1 = nn.Linear(width, hidden)
        self.fc2 = nn.Linear(hidden, width)
        self.dropout = dropout

    def forward(
        self,
        x: Tensor,
        mod: Tensor,
        attn_mask: Tensor | None = None,
        kv_prefix: tuple[Tensor, Tensor] | None = None,
        return_kv: bool = False,
    ):
        """x (B, T, W); mod (B, T, 6W) laid out [shift1, scale1+1, gate1, shift2, scale2+1, gate2].

        ``attn_mask`` (B or 1, 1, T, T) bool, True = may attend. ``kv_prefix`` ((B, H, l, hd) x 2)
        are cached keys/values of earlier tokens that the T tokens also attend to;
        ``return_kv`` also returns this call's keys and values.
        """
        B, T, W = x.shape
        sh1, sc1, g1, sh2, sc2, g2 = mod.chunk(6, dim=-1)
        h = torch.addcmul(sh1, F.layer_norm(x, (W,)), sc1)
        q, k, v = self.qkv(h).view(B, T, 3, self.heads, W // self.heads).permute(2, 0, 3, 1, 4)
        kk, vv = (
            (k, v)
            if kv_prefix is None
            else (torch.cat([kv_prefix[0], k], 2), torch.cat([kv_prefix[1], v], 2))
        )
        a = F.scaled_dot_product_attention(
            q, kk, vv, attn_mask=attn_mask, dropout_p=self.dropout if self.training else 0.0
        )
        a = self.proj(a.transpose(1, 2).reshape(B, T, W))
        x = torch.addcmul(x, g1, a)
        h = torch.addcmul(sh2, F.layer_norm(x, (W,)), sc2)
        # exact (erf) GELU: on CPUs the tanh approximation is several times slower
        h = self.fc2(F.gelu(self.fc1(h)))
        if self.dropout and self.training:
            h = F.dropout(h, self.dropout)
        out = torch.addcmul(x, g2, h)
        return (out, k, v) if return_kv else out


def _has_prefix(prefix_len: int | Tensor | None) -> bool:
    if prefix_len is None:
        return False
    if isinstance(prefix_len, int):
        return prefix_len > 0
    return True


def scale_one_vector(width: int, depth: int, final: bool) -> Tensor:
    """(M,) vector with 1 at every 'scale' slot: folds AdaLN's "1 + scale" into the modulation."""
    W = width
    one = torch.zeros(depth * 6 * W + (2 * W if final else 0))
    for i in range(depth):
        one[i * 6 * W + W : i * 6 * W + 2 * W] = 1.0
        one[i * 6 * W + 4 * W : i * 6 * W + 5 * W] = 1.0
    if final:
        one[depth * 6 * W + W :] = 1.0
    return one


@dataclass
class Conditioning:
    """Per-chunk conditioning, computed once and reused across every solver step.

    ``audio_mod`` (B, T, M) holds the audio half of every block's AdaLN modulation and of the
    final layer, with the scales' "+1" folded in; M = depth*6W + 2W.
    """

    audio_mod: Tensor
    extras: dict[str, Any] = field(default_factory=dict)


class DiT(nn.Module):
    """Velocity estimator. See the module docstring for the conditioning layout."""

    def __init__(self, cfg: DiTConfig) -> None:
        super().__init__()
        self.cfg = cfg
        W = cfg.width
        self.in_proj = nn.Linear(cfg.motion_dim, W)
        if cfg.pos_encoding == "learned":
            self.pos = nn.Parameter(sinusoidal_positions(cfg.max_len, W).clone())
        else:
            self.register_buffer("pos", sinusoidal_positions(cfg.max_len, W), persistent=False)
        self.time = TimeEmbedder(W, cfg.time_freq_dim, cfg.time_scale)
        self.audio = AudioEncoder(cfg.audio_dim, W, cfg.audio_kernel, separable=cfg.audio_conv == "separable")
        self.blocks = nn.ModuleList(
            DiTBlock(W, cfg.heads, cfg.mlp_ratio, cfg.dropout) for _ in range(cfg.depth)
        )
        # AdaLN-Zero: one Linear over concat(SiLU(time_emb), SiLU(audio_emb)) per block and for
        # the final layer, stored split into its time and audio halves and stacked over blocks
        # (rows [i*6W, (i+1)*6W) belong to block i, the last 2W rows to the final layer).
        M = self.mod_dim
        self.mod_t = nn.Linear(W, M)
        self.mod_a = nn.Linear(W, M, bias=False)
        self.out = nn.Linear(W, cfg.motion_dim)
        for lin in (self.mod_t, self.mod_a, self.out):
            nn.init.zeros_(lin.weight)
            if lin.bias is not None:
                nn.init.zeros_(lin.bias)
        self.register_buffer(
            "scale_one", scale_one_vector(cfg.width, cfg.depth, final=True), persistent=False
        )

    # ----- modulation bookkeeping -------------------------------------------------------------
    @property
    def mod_dim(self) -> int:
        return self.cfg.depth * 6 * self.cfg.width + 2 * self.cfg.width

    def prepare(self, audio: Tensor) -> Conditioning:
        """Audio (B, T, A) -> per-chunk :class:`Conditioning` (independent of flow time)."""
        if audio.dim() != 3 or audio.shape[-1] != self.cfg.audio_dim:
            raise ConfigError(f"DiT: audio must be (B, T, {self.cfg.audio_dim}), got {tuple(audio.shape)}")
        a = F.silu(self.audio(audio))
        return Conditioning(audio_mod=self.mod_a(a) + self.scale_one.to(a.dtype), extras={"audio_emb": a})

    def time_silu(self, t: Tensor, batch: int, clean_rows: bool) -> Tensor:
        """SiLU(time embedding) for t (B,) -> (B, W); with ``clean_rows`` (2B, W), rows B.. at time 1."""
        t = t.reshape(-1).to(self.in_proj.weight.device)
        if t.numel() == 1 and batch > 1:
            t = t.expand(batch)
        if clean_rows:
            t = torch.cat([t, torch.ones_like(t)])
        return F.silu(self.time(t))

    @staticmethod
    def combine(audio_mod: Tensor, time_mod: Tensor, prefix_len: int | Tensor | None) -> Tensor:
        """audio part (B, T, M) + time part ((B, M), or (2B, M) with clean rows) -> (B, T, M)."""
        B, T, _ = audio_mod.shape
        if not _has_prefix(prefix_len):
            return audio_mod + time_mod[:B, None, :]
        tm = time_mod.view(2, B, 1, -1)
        frames = torch.arange(T, device=audio_mod.device)
        pl = torch.as_tensor(prefix_len, device=audio_mod.device).reshape(-1, 1)  # (B or 1, 1)
        clean = (frames[None, :] < pl)[..., None]  # (B or 1, T, 1)
        return audio_mod + torch.where(clean, tm[1], tm[0])

    def modulation(self, cond: Conditioning, t: Tensor, prefix_len: int | Tensor | None = None) -> Tensor:
        """Full per-token modulation (B, T, M) for flow time t (B,); frames < prefix_len at time 1."""
        B = cond.audio_mod.shape[0]
        e = self.time_silu(t, B, _has_prefix(prefix_len))
        return self.combine(cond.audio_mod, self.mod_t(e), prefix_len)

    # ----- forward ------------------------------------------------------------------------------
    def embed(self, x: Tensor) -> Tensor:
        """Noisy motion (B, T, D) -> tokens (B, T, W)."""
        T = x.shape[1]
        if T > self.cfg.max_len:
            raise ConfigError(f"DiT: window of {T} frames exceeds max_len {self.cfg.max_len}")
        return self.in_proj(x) + self.pos[:T].to(x.dtype)

    def block_mod(self, mod: Tensor, i: int) -> Tensor:
        W = self.cfg.width
        return mod[..., i * 6 * W : (i + 1) * 6 * W]

    def head(self, h: Tensor, mod: Tensor) -> Tensor:
        """Final AdaLN + linear: tokens (B, T, W) -> velocity (B, T, D)."""
        return self.head_final(h, mod[..., self.cfg.depth * 6 * self.cfg.width :])

    def head_final(self, h: Tensor, fmod: Tensor) -> Tensor:
        """Final layer given only its modulation fmod (B, T, 2W) = [shift, scale+1]."""
        W = self.cfg.width
        return self.out(torch.addcmul(fmod[..., :W], F.layer_norm(h, (W,)), fmod[..., W : 2 * W]))

    def prefix_mask(self, T: int, prefix_len: int | Tensor | None, device: torch.device) -> Tensor | None:
        """Attention mask (B or 1, 1, T, T) isolating the clean prefix, or None."""
        if self.cfg.prefix_attention != "isolated" or not _has_prefix(prefix_len):
            return None
        pl = torch.as_tensor(prefix_len, device=device).reshape(-1, 1, 1, 1)
        idx = torch.arange(T, device=device)
        # query i may attend key j unless i is a prefix frame and j is not
        return ~((idx[:, None] < pl) & (idx[None, :] >= pl))

    def forward_prepared(
        self,
        x: Tensor,
        mod: Tensor,
        block_residuals: list[Tensor] | None = None,
        prefix_len: int | Tensor | None = None,
    ) -> Tensor:
        """x (B, T, D), mod (B, T, M) from :meth:`modulation` -> velocity (B, T, D)."""
        if block_residuals is not None and len(block_residuals) != len(self.blocks):
            raise ConfigError(
                f"DiT: got {len(block_residuals)} block residuals for {len(self.blocks)} blocks"
            )
        mask = self.prefix_mask(x.shape[1], prefix_len, x.device)
        h = self.embed(x)
        for i, blk in enumerate(self.blocks):
            h = blk(h, self.block_mod(mod, i), attn_mask=mask)
            if block_residuals is not None:
                h = h + block_residuals[i]
        return self.head(h, mod)

    def prefix_cache(self, prefix: Tensor, mod_p: Tensor) -> list[tuple[Tensor, Tensor]]:
        """Keys/values of the clean prefix (B, l, D) in every block, given its modulation (B, l, M).

        Valid with isolated prefix attention: the prefix then never sees the noisy frames, so
        these are the same at every solver step of the chunk.
        """
        h = self.embed(prefix)
        kv = []
        for i, blk in enumerate(self.blocks):
            h, k, v = blk(h, self.block_mod(mod_p, i), return_kv=True)
            kv.append((k, v))
        return kv

    def forward_new(
        self, x_new: Tensor, mod_new: Tensor, kv: list[tuple[Tensor, Tensor]], offset: int
    ) -> Tensor:
        """Velocity of the non-prefix frames x_new (B, n, D) at positions offset.. given the prefix cache."""
        n = x_new.shape[1]
        if offset + n > self.cfg.max_len:
            raise ConfigError(f"DiT: window of {offset + n} frames exceeds max_len {self.cfg.max_len}")
        h = self.in_proj(x_new) + self.pos[offset : offset + n].to(x_new.dtype)
        for i, blk in enumerate(self.blocks):
            h = blk(h, self.block_mod(mod_new, i), kv_prefix=kv[i])
        return self.head(h, mod_new)

    def forward(
        self,
        x: Tensor,
        t: Tensor,
        audio: Tensor,
        block_residuals: list[Tensor] | None = None,
        prefix_len: int | Tensor | None = None,
        cond: Conditioning | None = None,
    ) -> Tensor:
        """Velocity for noisy motion x (B, T, D) at flow time t (B,) given audio (B, T, A).

        ``prefix_len`` (int or (B,)) marks the first frames as clean (time 1);
        ``cond`` reuses a :meth:`prepare` result instead of re-encoding ``audio``.
        """
        if x.dim() != 3 or x.shape[-1] != self.cfg.motion_dim:
            raise ConfigError(f"DiT: x must be (B, T, {self.cfg.motion_dim}), got {tuple(x.shape)}")
        if cond is None:
            if audio.shape[:2] != x.shape[:2]:
                raise ConfigError(f"DiT: audio {tuple(audio.shape)} does not match motion {tuple(x.shape)}")
            cond = self.prepare(audio)
        mod = self.modulation(cond, t, prefix_len)
        return self.forward_prepared(x, mod, block_residuals, prefix_len)

    def velocity_fn(self, audio: Tensor) -> PreparedVelocity:
        """Velocity ``v(x, t, prefix_len=None)`` with the audio conditioning computed once.

        The samplers also use its grid interface (``bind_grid`` / ``step``), which takes the
        time modulation of every solver step from a cached table instead of recomputing it.
        """
        return PreparedVelocity(self, self.prepare(audio))

    def time_table(self, ts: Tensor, lin: nn.Linear | None = None, key: Any = None) -> Tensor:
        """Time part of the modulation for every time in ts (S,) -> (S, M), cached.

        The table depends only on the weights and the solver grid, so it is computed once per
        (grid, dtype, device) and reused by every chunk; the cache key includes the
        parameters' version counters, so an optimiser step or a state-dict load invalidates it.
        ``lin`` selects another modulation linear over the same time embedding (the
        ControlNet copy's). ``key`` names the grid (e.g. ``("euler", 50)``) so that no
        device-to-host copy is needed to look it up (required inside CUDA-graph capture).
        """
        lin = self.mod_t if lin is None else lin
        params = list(self.time.parameters()) + list(lin.parameters())
        if key is None:
            key = tuple(float(v) for v in ts.detach().reshape(-1).cpu().tolist())
        key = (id(lin), key, ts.device, lin.weight.dtype)
        version = tuple(p._version for p in params) + tuple(p.data_ptr() for p in params)
        cache = self.__dict__.setdefault("_time_cache", {})
        hit = cache.get(key)
        if hit is not None and hit[0] == version and not torch.is_grad_enabled():
            return hit[1]
        table = lin(F.silu(self.time(ts.reshape(-1))))
        if not torch.is_grad_enabled():
            if len(cache) > 16:
                cache.clear()
            cache[key] = (version, table)
        return table

    def cached_tensors(self) -> list[Tensor]:
        """The cached time tables (see :meth:`time_table`): a CUDA graph reads them by address,
        so its owner keeps them alive even when the cache is cleared or rebuilt."""
        return [hit[1] for hit in self.__dict__.get("_time_cache", {}).values()]


class PreparedVelocity:
    """A DiT velocity with per-chunk conditioning; see :meth:`DiT.velocity_fn`.

    Grid interface used by the samplers: ``bind_grid(ts (S,), prefix_len)`` once, then
    ``step(x, k)`` per solver step. The per-token modulation lives in one buffer whose clean
    prefix rows are written once per chunk; each step only adds the step's time row to the
    other rows, in place.
    """

    def __init__(self, model: DiT, cond: Conditioning) -> None:
        self.model, self.cond = model, cond
        self.table: Tensor | None = None

    def __call__(self, x: Tensor, t: Tensor, prefix_len: int | Tensor | None = None) -> Tensor:
        x = x.to(self.cond.audio_mod.dtype)
        return self.model.forward_prepared(
            x, self.model.modulation(self.cond, t, prefix_len), prefix_len=prefix_len
        )

    def bind_grid(
        self,
        ts: Tensor,
        prefix_len: int | None,
        key: Any = None,
        prefix: Tensor | None = None,
        times: Sequence[float] | None = None,
    ) -> None:
        """Once per chunk: the grid's time table, the modulation buffer, and (clean prefix given,
        isolated prefix attention) the prefix's keys/values, so steps only run the new frames.
        ``times`` (the grid on the host) is part of the grid interface; every step of the DiT
        alone runs the same network, so nothing here depends on it."""
        m, am = self.model, self.cond.audio_mod
        self.l = int(prefix_len or 0)
        self.table = m.time_table(ts.to(am.device), key=key).to(am.dtype)
        self.buf = am.clone()
        self.kv = None
        if self.l:
            one = m.time_table(torch.ones(1, device=am.device), key="clean").to(am.dtype)[0]
            self.buf[:, : self.l] += one
            if prefix is not None and m.cfg.prefix_attention == "isolated":
                self.kv = m.prefix_cache(prefix.to(am.dtype), self.buf[:, : self.l])

    def modulation_at(self, k: int) -> Tensor:
        l, am = self.l, self.cond.audio_mod
        assert self.table is not None, "bind_grid() first"
        torch.add(am[:, l:], self.table[k], out=self.buf[:, l:])
        return self.buf

    def step(self, x: Tensor, k: int) -> Tensor:
        # the solver may keep its state in a wider dtype than the network (fp32 state, bf16
        # network): Euler increments of dt * v are below bf16's resolution near |x| ~ 1
        x = x.to(self.cond.audio_mod.dtype)
        mod = self.modulation_at(k)
        if self.kv is None:
            return self.model.forward_prepared(x, mod, prefix_len=self.l or None)
        l = self.l
        v = x.new_zeros(x.shape)  # the prefix rows are clamped by the sampler: zero velocity
        v[:, l:] = self.model.forward_new(x[:, l:], mod[:, l:], self.kv, l)
        return v


# ----- size report --------------------------------------------------------------------------------
def count_params(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def analytic_flops(cfg: DiTConfig, frames: int, prepared: bool = True) -> int:
    """Forward FLOPs (2 per multiply-add) of one velocity evaluation on ``frames`` frames.

    ``prepared=True`` counts a solver step with the audio conditioning precomputed (the
    audio encoder and audio-modulation matmul run once per chunk and are excluded);
    ``prepared=False`` counts a stand-alone forward including them.
    """
    W, T, D, A = cfg.width, frames, cfg.motion_dim, cfg.audio_dim
    hid = int(round(W * cfg.mlp_ratio))
    M = cfg.depth * 6 * W + 2 * W
    macs = T * D * W  # in_proj
    macs += cfg.time_freq_dim * W + W * W + W * M  # time MLP + time modulation (per sample)
    per_block = T * (3 * W * W + W * W + 2 * W * hid) + 2 * T * T * W  # linears + QK^T and AV
    macs += cfg.depth * per_block
    macs += T * W * D  # out
    if not prepared:
        conv = cfg.audio_kernel * W + W * W if cfg.audio_conv == "separable" else cfg.audio_kernel * W * W
        macs += T * (A * W + conv + W * W)  # audio encoder
        macs += T * W * M  # audio modulation
    return 2 * macs


def measured_flops(model: DiT, frames: int) -> int:
    """FLOPs of one stand-alone forward counted by torch.utils.flop_counter."""
    from torch.utils.flop_counter import FlopCounterMode

    cfg = model.cfg
    x = torch.zeros(1, frames, cfg.motion_dim)
    a = torch.zeros(1, frames, cfg.audio_dim)
    with torch.no_grad(), FlopCounterMode(display=False) as fc:
        model(x, torch.zeros(1), a)
    return int(fc.get_total_flops())


def size_table(
    motion_dim: int = 75, frames: int = CLIP_LEN, steps: int = DEFAULT_FLOW_STEPS
) -> list[dict[str, Any]]:
    rows = []
    for name in PRESETS:
        cfg = preset_config(name, motion_dim)
        with torch.device("meta"):
            n_params = count_params(DiT(cfg))
        row = dict(
            preset=name,
            width=cfg.width,
            depth=cfg.depth,
            heads=cfg.heads,
            mlp_ratio=cfg.mlp_ratio,
            params=n_params,
            gflops_forward=analytic_flops(cfg, frames, prepared=False) / 1e9,
            gflops_step_prepared=analytic_flops(cfg, frames, prepared=True) / 1e9,
        )
        row["tflops_sample"] = (
            analytic_flops(cfg, frames, prepared=False)
            + (steps - 1) * analytic_flops(cfg, frames, prepared=True)
        ) / 1e12
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> None:
    import argparse

    p = argparse.ArgumentParser(description="Parameter count and FLOPs of the DiT presets.")
    p.add_argument("--motion-dim", type=int, default=75, help="motion vector size D (default 75 = 23 joints)")
    p.add_argument("--frames", type=int, default=CLIP_LEN)
    p.add_argument("--steps", type=int, default=DEFAULT_FLOW_STEPS)
    p.add_argument("--check", action="store_true", help="also count FLOPs with torch.utils.flop_counter")
    args = p.parse_args(argv)
    rows = size_table(args.motion_dim, args.frames, args.steps)
    print(f"DiT presets, D={args.motion_dim}, {args.frames} frames, {args.steps} Euler steps")
    print(
        "| preset | blocks x width (heads, mlp) | params | GFLOPs/forward | GFLOPs/step (prepared) | TFLOPs/sample |"
    )
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['preset']} | {r['depth']} x {r['width']} ({r['heads']}, {r['mlp_ratio']:g}) | "
            f"{r['params'] / 1e6:.2f} M | {r['gflops_forward']:.2f} | {r['gflops_step_prepared']:.2f} | "
            f"{r['tflops_sample']:.3f} |"
        )
    print(
        "REFERENCE (the authors' released model, 6 Conformer blocks x 512, time embedding 1280): "
        "46.56 M params, 99.81 M with the text ControlNet; `paper` is sized to it, `w1280` is the "
        "paper's text read as width 1280."
    )
    print(
        "This DiT's AdaLN reads concat(time, audio) (2W -> 6W per block, the paper's concatenation); "
        "with a streaming prefix cache a solver step runs only the new frames (about half the "
        "per-step FLOPs above for 30 + 30 frames)."
    )
    if args.check:
        for name in PRESETS:
            if name == "w1280":
                continue  # counting the paper model runs it; the analytic count is exact for linears
            m = DiT(preset_config(name, args.motion_dim))
            print(
                f"flop_counter {name}: {measured_flops(m, args.frames) / 1e9:.3f} GFLOPs "
                f"(analytic {analytic_flops(m.cfg, args.frames, prepared=False) / 1e9:.3f})"
            )


if __name__ == "__main__":
    main()
