"""The released text ControlNet (ProActRobot/ProAct-Official, commit 6b3affcc,
``ControlNet_DiT`` in src/motion/model/model_for_interaction_7_cfg_mfcc.py) in proact's
streaming convention: what :class:`~proact.motion.streaming.StreamingGenerator` drives when the
runtime loads an imported ControlNet (``controlnet=<model.pt>``), the way it drives proact's own
:class:`~proact.motion.controlnet.ControlNetDiT`.

The maths is :class:`~proact.motion.official.model.OfficialControlNet`'s, with flow time t in
place of the release's integer step s = round(t (n_timestep - 1)) and one dialogue state for
every frame (the import's ``stream_state``):

    e = TimeEmbedding(s) + S[state];  c_a = e + a,  c_u = e + u  (the base's conditioning)
    C = Text(tokens, T)  (B, T, W)    -- once per intention: it reads neither x_t nor t
    c' = w_a c_a + w_t (e + C)
    h_0 = MotionIn(x_t);  h_i = B_i(h_{i-1}; c_a, c_u) + g sigmoid(r_i) B'_i(B_i(...); c', c_u)
    v = Final'(h_depth; c')

with g the stream's control scale (1 for the release; proact's ramp lowers it). Without an
intention the generator runs ``self.base`` (:class:`OfficialFlowNet`), the released audio model
alone, as the release's server does without text. The caption tokens are whatever the
checkpoint's text encoder gives (CLIP ViT-B/32's 77 x 512 last hidden states in the release,
:mod:`proact.motion.official.text`); the padding rule is the release's (all-zero tokens hidden).
"""

from __future__ import annotations

from typing import Any, cast

import torch
from torch import Tensor

from proact.errors import ConfigError
from proact.motion.official.config import OfficialConfig
from proact.motion.official.fast import GROUP_ROWS, PreparedOfficialVelocity
from proact.motion.official.layers import ConformerBlock
from proact.motion.official.model import ControlBranch, OfficialFlowNet, StreamDims


class OfficialFlowControlNet(ControlBranch):
    """The released ControlNet, ``v(x, t, audio, text_ctx)``; parameters named as
    :class:`OfficialControlNet`'s, so an imported ControlNet's state_dict loads strictly."""

    #: False: :meth:`velocity_fn` runs the plain forward at every call (and the base's), the
    #: reference the prepared velocities are tested against
    prepared: bool = True

    def __init__(self, cfg: OfficialConfig, state: int) -> None:
        super().__init__()
        if not cfg.controlnet:
            raise ConfigError("OfficialFlowControlNet needs a config with controlnet=True")
        self.official = cfg
        self.base: OfficialFlowNet = OfficialFlowNet(cfg, state)
        self.add_control_branch(cfg)

    @property
    def cfg(self) -> OfficialConfig:
        return self.official

    @property
    def stream_cfg(self) -> StreamDims:
        return self.base.stream_cfg

    @property
    def text_dim(self) -> int:
        return self.official.text_dim

    def encode_text(self, text: Tensor, text_mask: Tensor | None, frames: int) -> Tensor:
        """Caption tokens (B, L, E) -> the per-frame text context C (B, T, W), once per intention.

        Tokens past ``text_length`` are dropped (the release's tokenizer truncates to its 77);
        masked tokens are zeroed, so the release's rule (all-zero tokens are padding) hides them.

        Raises:
            ConfigError: tokens of another feature size than the checkpoint's ``text_dim``, or
                a window longer than the text encoder's time queries.
        """
        cfg = self.official
        if text.dim() != 3 or text.shape[-1] != cfg.text_dim:
            raise ConfigError(
                f"official ControlNet: caption tokens must be (B, L, {cfg.text_dim}) (the text "
                f"encoder it was trained with), got {tuple(text.shape)}"
            )
        if frames > cfg.text_time_len:
            raise ConfigError(
                f"official ControlNet: a {frames}-frame window exceeds the text branch's "
                f"{cfg.text_time_len} time queries"
            )
        text = text[:, : cfg.text_length].to(self.w_text.dtype)
        if text_mask is not None:
            text = text * text_mask[:, : cfg.text_length, None].to(text.dtype)
        return self.text(text, frames)

    def forward(
        self,
        x: Tensor,
        t: Tensor | float,
        audio: Tensor,
        text_ctx: Tensor,
        control_scale: float | Tensor = 1.0,
        prefix_len: int | Tensor | None = None,
    ) -> Tensor:
        """The velocity (B, T, D) at flow time t; ``prefix_len`` is not read (see OfficialFlowNet)."""
        base = self.base
        B = x.shape[0]
        steps, state = base.flow_steps(t, B, x.device), base.states(B, x.device)
        base.check_inputs(x, audio, state)
        c_a, c_u, e = base.conditioning(steps, audio, state)
        c_ctrl = self.control_conditioning(c_a, e, text_ctx, x.shape[1])
        h = base.motion_in(x.transpose(1, 2)).transpose(1, 2)
        gates = self.gates(control_scale)
        for i, (main, ctrl) in enumerate(zip(base.blocks, self.control_blocks, strict=True)):
            h = main(h, c_a, c_u)
            h = h + gates[i] * ctrl(h, c_ctrl, c_u)
        return self.control_final(h, c_ctrl)

    def control_conditioning(self, c_a: Tensor, e: Tensor, text_ctx: Tensor, frames: int) -> Tensor:
        """c' = w_a c_a + w_t (e + C[:T]) (B, T, W)."""
        ctx = text_ctx[:, :frames].to(c_a.dtype)
        if ctx.shape[1] != frames or ctx.shape[-1] != self.official.width:
            raise ConfigError(
                f"official ControlNet: text context {tuple(text_ctx.shape)} does not cover "
                f"{frames} frames of width {self.official.width}"
            )
        return self.w_audio * c_a + self.w_text * (e + ctx)

    def gates(self, control_scale: float | Tensor = 1.0) -> Tensor:
        """g sigmoid(r) (depth,); g = 1 leaves the release's gates untouched (bit for bit)."""
        gates = torch.sigmoid(self.res_scales)
        if isinstance(control_scale, float) and control_scale == 1.0:
            return gates
        return gates * control_scale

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
        """``v(x, t, prefix_len=None)`` on one window's audio and caption, what
        StreamingGenerator's samplers call (:class:`PreparedOfficialControlVelocity`); without a
        caption the base's prepared velocity.

        ``control_until``: steps at flow time >= it run the base alone (1.0: never).

        Raises:
            ConfigError: ``guidance`` != 1 (the release's server samples its ControlNet without
                classifier-free guidance and proact has no empty-caption branch for it), or a
                ``control_until`` outside (0, 1].
        """
        if float(guidance) != 1.0:
            raise ConfigError(
                f"official ControlNet: guidance={guidance}: the release samples its text branch "
                "unguided (is_cfg off); run with guidance=1"
            )
        if not 0.0 < float(control_until) <= 1.0:
            raise ConfigError(f"control_until must be in (0, 1], got {control_until}")
        self.base.prepared = self.prepared
        if text_ctx is None:
            if text is None:
                return self.base.velocity_fn(audio)
            text_ctx = self.encode_text(text, text_mask, audio.shape[1])
        if not self.prepared:
            ctx = text_ctx
            return lambda x, t, prefix_len=None: self(x, t, audio, ctx, control_scale)
        if float(control_until) < 1.0:  # some steps run the base: the per-call path
            return PreparedOfficialControlVelocity(self, audio, text_ctx, control_scale, float(control_until))
        return GridOfficialControlVelocity(self, audio, text_ctx, control_scale)


class PreparedOfficialControlVelocity:
    """``v(x, t, prefix_len=None)`` of :class:`OfficialFlowControlNet` on one window's audio
    and text context, with what does not depend on the solver state computed once: the audio
    embeddings a, u, every block's positional projection PE[:T] W_p (base and copy) and the
    causal mask. Per call the same operations as :meth:`OfficialFlowControlNet.forward`, in the
    same order (equal to it in the tests to 1e-5; bit for bit on this machine's CPU)."""

    def __init__(
        self,
        net: OfficialFlowControlNet,
        audio: Tensor,
        text_ctx: Tensor,
        control_scale: float | Tensor = 1.0,
        control_until: float = 1.0,
    ) -> None:
        base = net.base
        cfg = net.official
        if audio.dim() != 3 or audio.shape[-1] != 2 * cfg.stream_dim or audio.shape[1] > cfg.max_len:
            raise ConfigError(
                f"official ControlNet: audio must be (B, <= {cfg.max_len}, {2 * cfg.stream_dim}), "
                f"got {tuple(audio.shape)}"
            )
        B, T, _ = audio.shape
        self.net, self.audio, self.until = net, audio, control_until
        self.main = cast("list[ConformerBlock]", list(base.blocks))
        self.ctrl = cast("list[ConformerBlock]", list(net.control_blocks))
        self.a, self.u = base.audio_embedding(audio)
        self.pos_main = [b.attn.positions(T) for b in self.main]
        self.pos_ctrl = [b.attn.positions(T) for b in self.ctrl]
        self.banned = self.main[0].attn.banned(T, audio.device)
        self.state = base.states(B, audio.device)
        ctx = text_ctx if text_ctx.shape[0] == B else text_ctx.expand(B, -1, -1)
        self.ctx = ctx[:, :T].to(self.a.dtype)
        self.gates = net.gates(control_scale)
        self.base_v = base.velocity_fn(audio) if control_until < 1.0 else None

    def __call__(self, x: Tensor, t: Tensor | float, prefix_len: int | Tensor | None = None) -> Tensor:
        net, base = self.net, self.net.base
        if x.shape[:2] != self.audio.shape[:2] or x.shape[-1] != net.official.motion_dim:
            raise ConfigError(
                f"official ControlNet: x {tuple(x.shape)} does not match the window's audio "
                f"{tuple(self.audio.shape)}"
            )
        if self.base_v is not None and float(torch.as_tensor(t).reshape(-1)[0]) >= self.until:
            return self.base_v(x, t)
        x = x.to(self.a.dtype)
        e = base.step_embedding(base.flow_steps(t, x.shape[0], x.device), self.state)
        c_a, c_u = e + self.a, e + self.u
        c_ctrl = net.control_conditioning(c_a, e, self.ctx, x.shape[1])
        h = base.motion_in(x.transpose(1, 2)).transpose(1, 2)
        for i, (main, ctrl) in enumerate(zip(self.main, self.ctrl, strict=True)):
            h = main.modulated(h, main.modulation(c_a, c_u), self.pos_main[i], self.banned)
            h = h + self.gates[i] * ctrl.modulated(
                h, ctrl.modulation(c_ctrl, c_u), self.pos_ctrl[i], self.banned
            )
        return net.control_final(h, c_ctrl)


class GridOfficialControlVelocity(PreparedOfficialControlVelocity):
    """:class:`PreparedOfficialControlVelocity` with the samplers' grid interface (``bind_grid``
    then ``step(x, k)``), which knows the solver's steps in advance:

    * the base blocks' modulations come from the audio model's prepared velocity
      (:class:`~proact.motion.official.fast.PreparedOfficialVelocity`: several steps in one GEMM
      per block, and in overlap-and-cache streaming the rows the previous window computed for
      the same audio reused; they read neither x_t nor the caption);
    * the copy's modulations M'_i = Linear(LN(SiLU([c'_k, c_u,k]))) of several steps in one GEMM
      per block (at batch 1 without autograd). They are not reused across windows: the text
      context C is indexed by the frame's place in the window, which moves as the window slides;
    * with a cached prefix of l frames the copy's final layer runs on the new frames only
      (the samplers overwrite the prefix rows of v, which are 0 here).

    Every step computes the operations of :meth:`OfficialFlowControlNet.forward` (tested within
    1e-5 of it; the grouped GEMMs may differ from per-step ones in the last bit).
    """

    def __init__(
        self,
        net: OfficialFlowControlNet,
        audio: Tensor,
        text_ctx: Tensor,
        control_scale: float | Tensor = 1.0,
    ) -> None:
        super().__init__(net, audio, text_ctx, control_scale)
        self.base_fast = PreparedOfficialVelocity(net.base, audio)
        self.steps: Tensor | None = None
        self.l = 0
        self.batched = False
        self.group: tuple[int, int, list[Tensor]] | None = None

    def bind_grid(
        self,
        ts: Tensor,
        prefix_len: int | None,
        key: Any = None,
        prefix: Tensor | None = None,
        times: Any = None,
    ) -> None:
        """Once per window: the grid's integer steps (``key`` / ``prefix`` / ``times`` unused)."""
        self.base_fast.bind_grid(ts, prefix_len)
        self.steps = self.net.base.flow_steps(ts.reshape(-1), ts.numel(), ts.device)
        self.l, self.group = int(prefix_len or 0), None
        self.batched = self.audio.shape[0] == 1 and not torch.is_grad_enabled()

    def _fill_group(self, k0: int) -> None:
        """The copy's modulations of steps k0 ... k0 + G - 1, G = GROUP_ROWS // T, per block."""
        assert self.steps is not None
        net, base = self.net, self.net.base
        k1 = min(self.steps.numel(), k0 + max(1, GROUP_ROWS // self.a.shape[1]))
        e = torch.cat([base.step_embedding(self.steps[j : j + 1], self.state) for j in range(k0, k1)])
        c_a, c_u = e + self.a, e + self.u  # (G, T, W)
        c_ctrl = net.control_conditioning(c_a, e, self.ctx, self.a.shape[1])
        self.group = (k0, k1, [ctrl.modulation(c_ctrl, c_u) for ctrl in self.ctrl])

    def _ctrl_modulation(self, i: int, c_ctrl: Tensor, c_u: Tensor, k: int) -> Tensor:
        if not self.batched:
            return self.ctrl[i].modulation(c_ctrl, c_u)
        if self.group is None or not self.group[0] <= k < self.group[1]:
            self._fill_group(k)
        assert self.group is not None
        return self.group[2][i][k - self.group[0]][None]

    def step(self, x: Tensor, k: int) -> Tensor:
        assert self.steps is not None, "bind_grid() first"
        net, base, bf = self.net, self.net.base, self.base_fast
        if x.shape[:2] != self.audio.shape[:2] or x.shape[-1] != net.official.motion_dim:
            raise ConfigError(
                f"official ControlNet: x {tuple(x.shape)} does not match the window's audio "
                f"{tuple(self.audio.shape)}"
            )
        bf.begin_step(k)
        x = x.to(self.a.dtype)
        e = base.step_embedding(self.steps[k : k + 1].expand(x.shape[0]), self.state)
        c_a, c_u = e + self.a, e + self.u
        c_ctrl = net.control_conditioning(c_a, e, self.ctx, x.shape[1])
        h = base.motion_in(x.transpose(1, 2)).transpose(1, 2)
        for i, (main, ctrl) in enumerate(zip(self.main, self.ctrl, strict=True)):
            h = main.modulated(h, bf.modulation(i, c_a, c_u, k), self.pos_main[i], self.banned)
            h = h + self.gates[i] * ctrl.modulated(
                h, self._ctrl_modulation(i, c_ctrl, c_u, k), self.pos_ctrl[i], self.banned
            )
        bf.end_step(k)
        if not self.l:
            return net.control_final(h, c_ctrl)
        v = x.new_zeros(x.shape)
        v[:, self.l :] = net.control_final(h[:, self.l :], c_ctrl[:, self.l :])
        return v
