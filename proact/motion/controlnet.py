"""Disentangled intention ControlNet on a frozen audio-driven DiT.

Structure (paper section 4.2, REFERENCE section 4):

* ``base``: the audio-driven :class:`~proact.motion.dit.DiT`, frozen (by default).
* ``blocks`` + ``mod_t``/``mod_a``: a trainable copy of the base's transformer blocks and of
  their AdaLN-Zero modulation, initialised from the base. The copy shares the base's frozen
  input projection, positional table, time embedder and audio encoder, so audio conditioning
  is still computed once per chunk and only the blocks are duplicated.
* text adapter: token features (B, L, E) -> Linear to the model width -> two Transformer
  decoder layers whose *queries are learned per-frame queries* and whose memory is the text
  tokens -> a zero-initialised Linear(W, W) whose output (B, T, W) is added to the copy's
  input tokens. Learned queries (rather than the copy's own motion tokens) make the text
  path independent of the noisy motion and of flow time, so it runs once per intention, not
  once per ODE step; the per-frame queries let the gesture have a temporal shape.
* ``zero_links``: one zero-initialised Linear(W, W) per block; its output on the copy's block
  stream is added to the base's block stream after the same block.

With ``text=None`` the forward *is* the base forward (the branch is skipped), and at
initialisation every link is zero, so the output equals the base exactly either way.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from proact.errors import ConfigError
from proact.motion.dit import (
    Conditioning,
    DiT,
    PreparedVelocity,
    _has_prefix,
    scale_one_vector,
    sinusoidal_positions,
)

NULL_CAPTION = ""
"""The caption of "no caption": what caption dropout trains on and guidance steers away from."""


@dataclass
class ControlConditioning:
    """Per-chunk conditioning of the ControlNet: the base's plus the copy's audio modulation
    and the text context (B, T, W) already through the zero projection."""

    base: Conditioning
    copy_audio_mod: Tensor
    text_ctx: Tensor
    scale: float | Tensor = 1.0


class TextAdapter(nn.Module):
    """Text tokens (B, L, E) + mask (B, L) -> per-frame control context (B, T, W)."""

    def __init__(
        self, text_dim: int, width: int, heads: int, layers: int, max_len: int, mlp_ratio: float
    ) -> None:
        super().__init__()
        self.inp = nn.Linear(text_dim, width)
        self.queries = nn.Parameter(sinusoidal_positions(max_len, width) * 0.1)
        layer = nn.TransformerDecoderLayer(
            width,
            heads,
            dim_feedforward=int(round(width * mlp_ratio)),
            dropout=0.0,
            activation="gelu",
            batch_first=True,
            norm_first=True,
        )
        self.decoder = nn.TransformerDecoder(layer, num_layers=layers)
        self.norm = nn.LayerNorm(width)
        self.proj = nn.Linear(width, width)  # zero-initialised: no control at init
        nn.init.zeros_(self.proj.weight)
        nn.init.zeros_(self.proj.bias)

    def features(self, text: Tensor, mask: Tensor | None, frames: int) -> Tensor:
        """The decoder's per-frame output (B, T, W), before the zero projection."""
        if frames > self.queries.shape[0]:
            raise ConfigError(
                f"ControlNet: window of {frames} frames exceeds the {self.queries.shape[0]} text queries"
            )
        B = text.shape[0]
        mem = self.inp(text.to(self.inp.weight.dtype))
        q = self.queries[:frames].unsqueeze(0).expand(B, -1, -1)
        pad = None if mask is None else ~mask.bool()
        return self.norm(self.decoder(q, mem, memory_key_padding_mask=pad))

    def forward(self, text: Tensor, mask: Tensor | None, frames: int) -> Tensor:
        return self.proj(self.features(text, mask, frames))


class ControlNetDiT(nn.Module):
    """Frozen DiT ``base`` + trainable block copy + text adapter + zero links.

    Args:
        base: the audio-driven backbone.
        text_dim: feature size E of the text encoder (384 MiniLM, 512 CLIP ViT-B/32).
        text_layers: decoder layers of the text adapter (paper: 2).
        freeze_base: set ``requires_grad=False`` on the base and keep it in eval mode. The
            joint-training ablation uses the same architecture with ``freeze_base=False``.
        text_modulation: also feed the text context into the copy's AdaLN modulation through
            a zero-initialised linear (per frame, once per chunk, beside the additive token
            path), so every copy block can gate on the text as class conditioning does in a
            DiT. Measured on synthdyad_text (4 x 128 backbone, 400 steps): with the additive
            path alone the adapter's output varied by 0.008 across captions at a norm of 3.4
            (the copy had learned the text corpus' domain shift, not the captions: equal loss
            with shuffled captions); with the modulation path 0.028.
        text_aux: add a training-only linear head on the text adapter's features that predicts
            the clean motion window from the caption alone (see :meth:`text_aux_prediction`).
            Behind two zero-initialised layers the adapter gets no gradient until the links
            have grown, and then only the share of the flow loss the caption explains (at low
            flow times); the head gives it a direct signal from the first step. Not used at
            inference.
        text_labels: the text corpus' gesture labels. Non-empty adds a training-only linear
            head that names the caption's gesture from the frame mean of the adapter's
            features (see :meth:`text_cls_logits`). The regression of ``text_aux`` spends
            most of its signal on the window's timing and pose; the label alone is what
            held-out wording has to be mapped to.
    """

    def __init__(
        self,
        base: DiT,
        text_dim: int,
        text_layers: int = 2,
        freeze_base: bool = True,
        text_heads: int | None = None,
        text_modulation: bool = True,
        text_aux: bool = False,
        text_labels: Sequence[str] = (),
    ) -> None:
        super().__init__()
        if not isinstance(base, DiT):
            raise ConfigError(f"ControlNetDiT: base must be a DiT, got {type(base).__name__}")
        if text_dim <= 0:
            raise ConfigError(f"ControlNetDiT: text_dim must be positive, got {text_dim}")
        cfg = base.cfg
        W, depth = cfg.width, cfg.depth
        self.base = base
        self.text_dim = int(text_dim)
        self.freeze_base = bool(freeze_base)
        self.blocks = copy.deepcopy(base.blocks)
        n = depth * 6 * W  # block rows of the base's stacked modulation (the final layer's excluded)
        self.mod_t = nn.Linear(W, n)
        self.mod_a = nn.Linear(W, n, bias=False)
        with torch.no_grad():
            self.mod_t.weight.copy_(base.mod_t.weight[:n])
            self.mod_t.bias.copy_(base.mod_t.bias[:n])
            self.mod_a.weight.copy_(base.mod_a.weight[:n])
        self.register_buffer("scale_one", scale_one_vector(W, depth, final=False), persistent=False)
        self.text = TextAdapter(text_dim, W, text_heads or cfg.heads, text_layers, cfg.max_len, cfg.mlp_ratio)
        self.text_mod: nn.Linear | None = None
        if text_modulation:  # zero-initialised like every other control path
            self.text_mod = nn.Linear(W, n)
            nn.init.zeros_(self.text_mod.weight)
            nn.init.zeros_(self.text_mod.bias)
        self.text_aux_head = nn.Linear(W, cfg.motion_dim) if text_aux else None
        self.text_labels = tuple(str(x) for x in text_labels)
        if len(set(self.text_labels)) != len(self.text_labels) or "" in self.text_labels:
            raise ConfigError(f"ControlNetDiT: text_labels must be distinct and non-empty, got {text_labels}")
        self.text_cls_head = nn.Linear(W, len(self.text_labels)) if self.text_labels else None
        self.zero_links = nn.ModuleList(nn.Linear(W, W) for _ in range(depth))
        for lin in self.zero_links:
            assert isinstance(lin, nn.Linear)
            nn.init.zeros_(lin.weight)
            nn.init.zeros_(lin.bias)
        if self.freeze_base:
            self.base.requires_grad_(False)
            self.base.eval()

    @property
    def cfg(self):
        return self.base.cfg

    def train(self, mode: bool = True):
        super().train(mode)
        if self.freeze_base:
            self.base.eval()
        return self

    def control_parameters(self) -> list[nn.Parameter]:
        """Everything except the base: what the ControlNet stage optimises."""
        base_ids = {id(p) for p in self.base.parameters()}
        return [p for p in self.parameters() if id(p) not in base_ids]

    # ----- conditioning -----------------------------------------------------------------------
    def encode_text(self, text: Tensor, text_mask: Tensor | None, frames: int) -> Tensor:
        """Text tokens (B, L, E) -> control context (B, T, W); once per intention."""
        if text.dim() != 3 or text.shape[-1] != self.text_dim:
            raise ConfigError(f"ControlNet: text must be (B, L, {self.text_dim}), got {tuple(text.shape)}")
        if text_mask is not None and text_mask.shape != text.shape[:2]:
            raise ConfigError(
                f"ControlNet: text_mask {tuple(text_mask.shape)} does not match text {tuple(text.shape)}"
            )
        return self.text(text, text_mask, frames)

    def text_aux_prediction(self, feats: Tensor) -> Tensor:
        """Clean motion (B, T, D) predicted from the caption alone, from the adapter's features
        ``feats = self.text.features(text, mask, frames)`` (B, T, W) (``text_aux=True`` only)."""
        if self.text_aux_head is None:
            raise ConfigError("ControlNet: text_aux_prediction needs a network built with text_aux=True")
        return self.text_aux_head(feats)

    def text_cls_logits(self, feats: Tensor) -> Tensor:
        """Gesture logits (B, K) over ``text_labels`` from the caption alone: a linear head on
        the frame mean of the adapter's features ``feats`` (B, T, W) (``text_labels`` only)."""
        if self.text_cls_head is None:
            raise ConfigError("ControlNet: text_cls_logits needs a network built with text_labels")
        return self.text_cls_head(feats.mean(dim=1))

    def prepare(
        self,
        audio: Tensor,
        text: Tensor | None = None,
        text_mask: Tensor | None = None,
        text_ctx: Tensor | None = None,
        scale: float | Tensor = 1.0,
    ) -> Conditioning | ControlConditioning:
        """Per-chunk conditioning; returns the base's :class:`Conditioning` when there is no text.

        ``text_ctx`` reuses a cached :meth:`encode_text` result (streaming: once per intention).
        """
        base_cond = self.base.prepare(audio)
        if text is None and text_ctx is None:
            return base_cond
        if text_ctx is None:
            assert text is not None
            text_ctx = self.encode_text(text, text_mask, audio.shape[1])
        return self.with_text(base_cond, text_ctx, scale)

    def with_text(
        self, base_cond: Conditioning, text_ctx: Tensor, scale: float | Tensor = 1.0
    ) -> ControlConditioning:
        """The branch's conditioning on top of an already prepared audio conditioning, so a
        second caption (guidance's empty one) does not re-encode the chunk's audio."""
        a = base_cond.extras["audio_emb"]
        B, T = a.shape[:2]
        if text_ctx.shape[0] != B:
            text_ctx = text_ctx.expand(B, -1, -1)
        ctx = text_ctx[:, :T].to(a.dtype)
        copy_mod = self.mod_a(a) + self.scale_one.to(a.dtype)
        if self.text_mod is not None:  # once per chunk: no per-step cost
            copy_mod = copy_mod + self.text_mod(F.silu(ctx))
        return ControlConditioning(base_cond, copy_mod, ctx, scale)

    # ----- forward ----------------------------------------------------------------------------
    def forward_prepared(
        self,
        x: Tensor,
        t: Tensor,
        cond: Conditioning | ControlConditioning,
        prefix_len: int | Tensor | None = None,
    ) -> Tensor:
        base = self.base
        if isinstance(cond, Conditioning):
            return base.forward_prepared(x, base.modulation(cond, t, prefix_len), prefix_len=prefix_len)
        B = x.shape[0]
        e = base.time_silu(t, B, _has_prefix(prefix_len))  # shared time embedding, one MLP call
        mod_b = base.combine(cond.base.audio_mod, base.mod_t(e), prefix_len)
        mod_c = base.combine(cond.copy_audio_mod, self.mod_t(e), prefix_len)
        return self.forward_mods(x, mod_b, mod_c, cond, prefix_len)

    def forward_mods(
        self,
        x: Tensor,
        mod_b: Tensor,
        mod_c: Tensor,
        cond: ControlConditioning,
        prefix_len: int | Tensor | None = None,
    ) -> Tensor:
        """Both streams given their full modulations (B, T, M) and (B, T, depth*6W)."""
        base = self.base
        mask = base.prefix_mask(x.shape[1], prefix_len, x.device)
        h = base.embed(x)
        hc = h + cond.text_ctx
        scale = cond.scale
        for i, (blk, cblk, link) in enumerate(zip(base.blocks, self.blocks, self.zero_links, strict=False)):
            hc = cblk(hc, base.block_mod(mod_c, i), attn_mask=mask)
            r = link(hc)
            if not (isinstance(scale, float) and scale == 1.0):
                r = r * scale
            h = blk(h, base.block_mod(mod_b, i), attn_mask=mask) + r
        return base.head(h, mod_b)

    # ----- fused inference path ---------------------------------------------------------------
    def stacked_weights(self) -> list[tuple[Tensor, ...]]:
        """Per block: base and copy weights stacked (2, in, out) for batched matmuls; cached.

        Rebuilt whenever a parameter changes (version counters) so it never goes stale. The
        version check reads host-side counters, which a compiled function cannot trace: the
        prepared velocity calls this once per chunk, outside the per-step network, and hands
        the tensors to :meth:`forward_fused` (``weights=``).
        """
        params = [p for blk in (*self.base.blocks, *self.blocks) for p in blk.parameters()]
        version = tuple(p._version for p in params) + tuple(p.data_ptr() for p in params) + (params[0].dtype,)
        hit = self.__dict__.get("_stacked")
        if hit is not None and hit[0] == version:
            return hit[1]
        out = []
        with torch.no_grad():
            for b, c in zip(self.base.blocks, self.blocks, strict=False):
                ws = []
                for name in ("qkv", "proj", "fc1", "fc2"):
                    lb, lc = getattr(b, name), getattr(c, name)
                    ws.append(torch.stack([lb.weight.t(), lc.weight.t()]).contiguous())
                    ws.append(torch.stack([lb.bias, lc.bias])[:, None, :].contiguous())
                out.append(tuple(ws))
        self.__dict__["_stacked"] = (version, out)
        return out

    def cached_tensors(self) -> list[Tensor]:
        """Every tensor of the inference caches (time tables, stacked weights). A CUDA graph
        reads them by address, so its owner keeps these alive (see proact.motion.graph_runner)."""
        hit = self.__dict__.get("_stacked")
        stacked = [t for ws in hit[1] for t in ws] if hit is not None else []
        return self.base.cached_tensors() + stacked

    def forward_fused(
        self,
        x: Tensor,
        mod: Tensor,
        fmod: Tensor,
        cond: ControlConditioning,
        kv: list[tuple[Tensor, Tensor]] | None = None,
        offset: int = 0,
        mask: Tensor | None = None,
        return_kv: bool = False,
        weights: list[tuple[Tensor, ...]] | None = None,
    ):
        """Inference forward with both streams batched: x (B, T, D) at positions offset..,
        mod (2, B, T, depth*6W) (base, copy block modulations), fmod (B, T, 2W) the base's
        final-layer modulation. Same function as :meth:`forward_mods`, about half the kernel
        launches. ``kv`` are cached prefix keys/values ((2B, H, l, hd) per block) that these
        tokens also attend to; ``return_kv`` returns this call's (the prefix cache). ``weights``:
        :meth:`stacked_weights`, fetched by the caller so that this function holds no host-side
        cache check (one graph under ``torch.compile``); None fetches them here."""
        base = self.base
        B, T, _ = x.shape
        W, H = base.cfg.width, base.cfg.heads
        h = base.in_proj(x) + base.pos[offset : offset + T].to(x.dtype)
        S = torch.stack([h, h + cond.text_ctx[:, offset : offset + T]]).view(2, B * T, W)
        scale = cond.scale
        new_kv = []
        for i, (wq, bq, wp, bp, w1, b1, w2, b2) in enumerate(
            self.stacked_weights() if weights is None else weights
        ):
            m = mod[..., i * 6 * W : (i + 1) * 6 * W].reshape(2, B * T, 6 * W)
            sh1, sc1, g1, sh2, sc2, g2 = m.chunk(6, dim=-1)
            y = torch.addcmul(sh1, F.layer_norm(S, (W,)), sc1)
            q, k, v = torch.baddbmm(bq, y, wq).view(2 * B, T, 3, H, W // H).permute(2, 0, 3, 1, 4)
            if return_kv:
                new_kv.append((k, v))
            if kv is not None:
                k, v = torch.cat([kv[i][0], k], 2), torch.cat([kv[i][1], v], 2)
            a = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
            a = torch.baddbmm(bp, a.transpose(1, 2).reshape(2, B * T, W), wp)
            S = torch.addcmul(S, g1, a)
            y = torch.addcmul(sh2, F.layer_norm(S, (W,)), sc2)
            y = torch.baddbmm(b2, F.gelu(torch.baddbmm(b1, y, w1)), w2)
            S = torch.addcmul(S, g2, y)
            r = self.zero_links[i](S[1])
            if not (isinstance(scale, float) and scale == 1.0):
                r = r * scale
            S[0].add_(r)
        out = base.head_final(S[0].view(B, T, W), fmod)
        return (out, new_kv) if return_kv else out

    def forward(
        self,
        x: Tensor,
        t: Tensor,
        audio: Tensor,
        text: Tensor | None = None,
        text_mask: Tensor | None = None,
        prefix_len: int | Tensor | None = None,
        control_scale: float | Tensor = 1.0,
    ) -> Tensor:
        """Velocity (B, T, D) for x (B, T, D), t (B,), audio (B, T, A), text (B, L, E) or None."""
        if text is None:
            return self.base(x, t, audio, prefix_len=prefix_len)
        if x.dim() != 3 or audio.shape[:2] != x.shape[:2]:
            raise ConfigError(
                f"ControlNet: audio {tuple(audio.shape)} does not match motion {tuple(x.shape)}"
            )
        return self.forward_prepared(
            x, t, self.prepare(audio, text, text_mask, scale=control_scale), prefix_len
        )

    def velocity_fn(
        self,
        audio: Tensor,
        text: Tensor | None = None,
        text_mask: Tensor | None = None,
        text_ctx: Tensor | None = None,
        control_scale: float | Tensor = 1.0,
        control_until: float = 1.0,
        guidance: float = 1.0,
        null_ctx: Tensor | None = None,
        guidance_until: float = 1.0,
    ):
        """Closure ``v(x, t, prefix_len=None)`` with audio and text conditioning computed once.

        ``control_until``: solver steps at flow time >= this run the base alone. The caption
        decides the gesture in the early, noisy steps; the late steps only refine detail,
        which the frozen base does with less high-frequency residual (and at the base's cost).
        1.0 (default) keeps the branch on for every step.

        ``guidance`` w != 1 (classifier-free guidance; needs a ControlNet trained with caption
        dropout): ``v = v_null + w (v_text - v_null)`` where ``v_null`` runs the same branch on
        ``null_ctx``, the context of the empty caption. It sharpens how much the motion follows
        the caption at the price of a second branch evaluation per guided step; steps at flow
        time >= ``guidance_until`` run unguided (the caption has decided the gesture by then).
        """
        if not 0.0 < float(control_until) <= 1.0:
            raise ConfigError(f"control_until must be in (0, 1], got {control_until}")
        if not 0.0 < float(guidance_until) <= 1.0:
            raise ConfigError(f"guidance_until must be in (0, 1], got {guidance_until}")
        cond = self.prepare(audio, text, text_mask, text_ctx=text_ctx, scale=control_scale)
        if isinstance(cond, Conditioning):
            return PreparedVelocity(self.base, cond)
        v = PreparedControlVelocity(self, cond, float(control_until))
        if float(guidance) == 1.0:
            return v
        if null_ctx is None:
            raise ConfigError("ControlNet guidance != 1 needs null_ctx (the empty caption's encode_text)")
        null = self.with_text(cond.base, null_ctx, control_scale)
        return GuidedControlVelocity(
            v,
            PreparedControlVelocity(self, null, float(control_until)),
            float(guidance),
            float(guidance_until),
        )


def _steps_before(ts: Tensor, until: float, times: Sequence[float] | None = None) -> list[bool] | None:
    """Which solver steps of grid ts (S,) lie before flow time ``until``; None when all do.

    ``times``: the same grid on the host (the samplers pass it), so the mask needs no device
    read-back and a chunk that switches the branch off mid-way can be graph-captured. Without
    it the grid is copied to the host (a sync; not capturable)."""
    if until >= 1.0:
        return None
    vals = list(times) if times is not None else ts.detach().float().cpu().tolist()
    if len(vals) != ts.shape[0]:
        raise ConfigError(f"bind_grid: {len(vals)} host times for a grid of {ts.shape[0]} steps")
    return [float(v) < until for v in vals]


class PreparedControlVelocity:
    """ControlNet velocity with per-chunk conditioning and cached time tables (both streams)."""

    def __init__(self, net: ControlNetDiT, cond: ControlConditioning, control_until: float = 1.0) -> None:
        self.net, self.cond = net, cond
        self.control_until = control_until
        self.base_v: PreparedVelocity | None = None

    def __call__(self, x: Tensor, t: Tensor, prefix_len: int | Tensor | None = None) -> Tensor:
        return self.net.forward_prepared(x.to(self.cond.copy_audio_mod.dtype), t, self.cond, prefix_len)

    def bind_grid(
        self,
        ts: Tensor,
        prefix_len: int | None,
        key: Any = None,
        prefix: Tensor | None = None,
        times: Sequence[float] | None = None,
    ) -> None:
        net, base, cond = self.net, self.net.base, self.cond
        self.weights = net.stacked_weights()
        am_b, am_c = cond.base.audio_mod, cond.copy_audio_mod
        n = am_c.shape[-1]  # depth * 6W block rows; the base's last 2W rows are its final layer
        dev, dt = am_b.device, am_b.dtype
        self.l = l = int(prefix_len or 0)
        tb = base.time_table(ts.to(dev), key=key).to(dt)
        tc = base.time_table(ts.to(dev), lin=net.mod_t, key=key).to(dt)
        # both streams' block modulations stacked on a leading axis of 2 (base, copy): every
        # block of the two streams then runs as one batched matmul per layer (see forward_fused)
        self.table = torch.stack([tb[:, :n], tc], dim=1)  # (S, 2, n)
        self.final_table = tb[:, n:]  # (S, 2W)
        self.am = torch.stack([am_b[..., :n], am_c])  # (2, B, T, n)
        self.am_final = am_b[..., n:]
        self.buf, self.buf_final = self.am.clone(), self.am_final.clone()
        self.kv, self.mask = None, None
        self.on = _steps_before(ts, self.control_until, times)
        if self.on is not None:
            self.base_v = PreparedVelocity(base, cond.base)
            self.base_v.bind_grid(ts, prefix_len, key=key, prefix=prefix, times=times)
        if l:
            one = torch.ones(1, device=dev)
            ob = base.time_table(one, key="clean").to(dt)[0]
            oc = base.time_table(one, lin=net.mod_t, key="clean").to(dt)[0]
            self.buf[0, :, :l] += ob[:n]
            self.buf[1, :, :l] += oc
            self.buf_final[:, :l] += ob[n:]
            if base.cfg.prefix_attention == "isolated":
                if prefix is not None:  # the prefix's keys/values, once per chunk, both streams
                    _, self.kv = net.forward_fused(
                        prefix.to(dt),
                        self.buf[:, :, :l],
                        self.buf_final[:, :l],
                        cond,
                        return_kv=True,
                        weights=self.weights,
                    )
                else:
                    self.mask = base.prefix_mask(am_b.shape[1], l, dev)

    def step(self, x: Tensor, k: int) -> Tensor:
        if self.on is not None and not self.on[k]:
            assert self.base_v is not None
            return self.base_v.step(x, k)
        l = self.l
        x = x.to(self.am.dtype)  # solver state may be fp32 around a bf16 network (see PreparedVelocity)
        torch.add(self.am[:, :, l:], self.table[k][:, None, None, :], out=self.buf[:, :, l:])
        torch.add(self.am_final[:, l:], self.final_table[k], out=self.buf_final[:, l:])
        if self.kv is None:
            return self.net.forward_fused(
                x, self.buf, self.buf_final, self.cond, mask=self.mask, weights=self.weights
            )
        v = x.new_zeros(x.shape)  # prefix rows are clamped by the sampler
        v[:, l:] = self.net.forward_fused(
            x[:, l:],
            self.buf[:, :, l:],
            self.buf_final[:, l:],
            self.cond,
            kv=self.kv,
            offset=l,
            weights=self.weights,
        )
        return v


class GuidedControlVelocity:
    """Classifier-free guidance over two prepared ControlNet velocities (caption, empty caption)."""

    def __init__(
        self,
        text: PreparedControlVelocity,
        null: PreparedControlVelocity,
        guidance: float,
        guidance_until: float = 1.0,
    ) -> None:
        self.text, self.null, self.w, self.until = text, null, guidance, guidance_until
        self.on: list[bool] | None = None

    def __call__(self, x: Tensor, t: Tensor, prefix_len: int | Tensor | None = None) -> Tensor:
        vt = self.text(x, t, prefix_len)
        if float(t.reshape(-1)[0]) >= self.until:
            return vt
        vn = self.null(x, t, prefix_len)
        return vn + self.w * (vt - vn)

    def bind_grid(
        self,
        ts: Tensor,
        prefix_len: int | None,
        key: Any = None,
        prefix: Tensor | None = None,
        times: Sequence[float] | None = None,
    ) -> None:
        self.text.bind_grid(ts, prefix_len, key=key, prefix=prefix, times=times)
        self.null.bind_grid(ts, prefix_len, key=key, prefix=prefix, times=times)
        self.on = _steps_before(ts, self.until, times)

    def step(self, x: Tensor, k: int) -> Tensor:
        vt = self.text.step(x, k)
        if self.on is not None and not self.on[k]:
            return vt
        vn = self.null.step(x, k)
        return vn + self.w * (vt - vn)
