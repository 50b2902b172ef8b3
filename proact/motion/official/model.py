"""The released audio model and its text ControlNet (ProActRobot/ProAct-Official, commit
6b3affcc, ``Gesture_DiT_interaction_7_cfg_mfcc`` and ``ControlNet_DiT``), written for proact.

Inputs, in the release's conventions: noisy motion x (B, T, D) (their 31 standardised values),
integer diffusion steps (B,) = round(t (n_timestep - 1)) of flow time t (0 noise, 1 data),
audio (B, T, 2 A) = agent || user features (181 each), a dialogue state (B,) or (B, T) in
{0, 1, 2}, and for the ControlNet caption tokens (B, L, E) (CLIP ViT-B/32 text features).

Conditioning: e_t = TimeEmbedding(step) + S[state];  a = Linear(agent audio),
u = [u_0; Linear(user audio)[:-1]] (the user's audio one frame late, u_0 learned);
c_a = e_t + a, c_u = e_t + u; with ``keep_audio=False`` (classifier-free guidance's
unconditional branch) a and u are replaced by learned null sequences N_a, N_u (window frames).
Output: the velocity v (B, T, D) of x_t = (1 - t) noise + t data.

ControlNet: the frozen base runs block by block; a trainable copy of the blocks reads the
base's stream with c_a' = w_a c_a + w_t (e_t + Text(tokens)) and c_u, and adds
sigmoid(r_i) x its output after block i; the copy's final layer decodes with c_a'.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch
from torch import Tensor, nn

from proact.errors import ConfigError
from proact.motion.official.config import OfficialConfig
from proact.motion.official.layers import ConformerBlock, FinalLayer, TextTimeEncoder, TimeEmbedding

if TYPE_CHECKING:
    from proact.motion.official.fast import PreparedOfficialVelocity


def _blocks(cfg: OfficialConfig) -> nn.ModuleList:
    diag = cfg.causal_diagonal if cfg.mask == "causalMask" else None
    return nn.ModuleList(
        ConformerBlock(cfg.width, cfg.heads, cfg.max_len, cfg.mlp_ratio, cfg.conv_kernel, diag)
        for _ in range(cfg.depth)
    )


class _ReleaseAudioNet(nn.Module):
    """The released audio model's layers and its step-convention pass (:meth:`release_forward`),
    shared by :class:`OfficialGestureNet` and :class:`OfficialFlowNet`, whose ``forward``
    signatures differ (release steps and state vs proact's flow time), so neither subclasses the other."""

    def __init__(self, cfg: OfficialConfig) -> None:
        super().__init__()
        self.cfg = cfg
        W = cfg.width
        self.time_embed = TimeEmbedding(cfg.time_dim, W)
        self.audio_in = nn.Linear(cfg.stream_dim, W)
        self.user_start = nn.Parameter(torch.zeros(1, 1, W))
        self.null_agent = nn.Parameter(torch.zeros(1, cfg.max_len, W))
        self.null_user = nn.Parameter(torch.zeros(1, cfg.max_len, W))
        self.state_embed = nn.Parameter(torch.zeros(3, W))
        self.motion_in = nn.Conv1d(cfg.motion_dim, W, 3, padding=1, padding_mode="replicate")
        self.blocks = _blocks(cfg)
        self.final = FinalLayer(W, cfg.motion_dim)

    def check_inputs(self, x: Tensor, audio: Tensor, state: Tensor) -> None:
        cfg = self.cfg
        if x.dim() != 3 or x.shape[-1] != cfg.motion_dim:
            raise ConfigError(f"official model: x must be (B, T, {cfg.motion_dim}), got {tuple(x.shape)}")
        if audio.shape[:2] != x.shape[:2] or audio.shape[-1] != 2 * cfg.stream_dim:
            raise ConfigError(
                f"official model: audio must be (B, T, {2 * cfg.stream_dim}) for x "
                f"{tuple(x.shape)}, got {tuple(audio.shape)}"
            )
        if x.shape[1] > cfg.max_len:
            raise ConfigError(f"official model: {x.shape[1]} frames exceed the window of {cfg.max_len}")
        if state.dtype.is_floating_point or (state.numel() and (state.min() < 0 or state.max() > 2)):
            raise ConfigError("official model: state must be integers in {0, 1, 2}")

    def audio_embedding(self, audio: Tensor) -> tuple[Tensor, Tensor]:
        """(a, u), each (B, T, W): the agent's audio embedded, the user's one frame late after u_0."""
        B = audio.shape[0]
        agent, user = audio.chunk(2, dim=-1)
        a = self.audio_in(agent)
        u = torch.cat([self.user_start.expand(B, 1, -1), self.audio_in(user)[:, :-1]], dim=1)
        return a, u

    def step_embedding(self, steps: Tensor, state: Tensor) -> Tensor:
        """e_t = TimeEmbedding(step) + S[state]: (B, 1, W) for a state (B,), (B, T, W) for (B, T)."""
        e = self.time_embed(steps.long())[:, None]
        s = self.state_embed[state.long()]
        return e + (s[:, None] if s.dim() == 2 else s)

    def conditioning(self, steps: Tensor, audio: Tensor, state: Tensor, keep_audio: bool = True):
        """(c_a, c_u, e_t): each (B, T or 1, W); see the module docstring."""
        T = audio.shape[1]
        e = self.step_embedding(steps, state)
        if keep_audio:
            a, u = self.audio_embedding(audio)
        else:
            if T != self.cfg.max_len:  # the learned nulls are whole windows
                raise ConfigError(f"official model: guidance needs {self.cfg.max_len}-frame windows, got {T}")
            a, u = self.null_agent, self.null_user
        return e + a, e + u, e

    def release_forward(
        self, x: Tensor, steps: Tensor, audio: Tensor, state: Tensor, keep_audio: bool = True
    ) -> Tensor:
        """The release's velocity v (B, T, D) at integer diffusion ``steps`` and dialogue ``state``."""
        self.check_inputs(x, audio, state)
        c_a, c_u, _ = self.conditioning(steps, audio, state, keep_audio)
        h = self.motion_in(x.transpose(1, 2)).transpose(1, 2)
        for block in self.blocks:
            h = block(h, c_a, c_u)
        return self.final(h, c_a)


class ControlBranch(nn.Module):
    """The ControlNet's parts beside its ``base`` (frozen by :meth:`add_control_branch`), named
    as the import maps them: the block copy, its final layer, the text encoder, the gates r and
    the weights w_t, w_a. Shared by :class:`OfficialControlNet` and the streaming
    :class:`~proact.motion.official.control.OfficialFlowControlNet`."""

    base: nn.Module
    control_blocks: nn.ModuleList
    control_final: FinalLayer
    text: TextTimeEncoder
    res_scales: nn.Parameter
    w_text: nn.Parameter
    w_audio: nn.Parameter

    def add_control_branch(self, cfg: OfficialConfig) -> None:
        self.base.requires_grad_(False)
        self.control_blocks = _blocks(cfg)
        self.control_final = FinalLayer(cfg.width, cfg.motion_dim)
        self.text = TextTimeEncoder(
            cfg.text_dim,
            cfg.text_width,
            cfg.text_layers,
            cfg.text_heads,
            cfg.text_ff_mult,
            cfg.text_length,
            cfg.text_time_len,
        )
        self.res_scales = nn.Parameter(torch.full((cfg.depth,), -3.0))
        self.w_text = nn.Parameter(torch.tensor(1.0))
        self.w_audio = nn.Parameter(torch.tensor(0.1))


class OfficialGestureNet(_ReleaseAudioNet):
    """The audio-driven model in the release's calling convention. See the module docstring
    for the conditioning."""

    def forward(
        self, x: Tensor, steps: Tensor, audio: Tensor, state: Tensor, keep_audio: bool = True
    ) -> Tensor:
        return self.release_forward(x, steps, audio, state, keep_audio)


class OfficialControlNet(ControlBranch):
    """The released text ControlNet around a frozen :class:`OfficialGestureNet`."""

    def __init__(self, cfg: OfficialConfig) -> None:
        super().__init__()
        if not cfg.controlnet:
            raise ConfigError("OfficialControlNet needs a config with controlnet=True")
        self.cfg = cfg
        self.base: OfficialGestureNet = OfficialGestureNet(cfg)
        self.add_control_branch(cfg)

    def forward(
        self, x: Tensor, steps: Tensor, audio: Tensor, state: Tensor, text: Tensor, keep_audio: bool = True
    ) -> Tensor:
        base, cfg = self.base, self.cfg
        base.check_inputs(x, audio, state)
        if text.dim() != 3 or text.shape[-1] != cfg.text_dim or text.shape[1] > cfg.text_length:
            raise ConfigError(
                f"official ControlNet: text must be (B, <= {cfg.text_length}, {cfg.text_dim}), "
                f"got {tuple(text.shape)}"
            )
        c_a, c_u, e = base.conditioning(steps, audio, state, keep_audio)
        c_ctrl = self.w_audio * c_a + self.w_text * (e + self.text(text, x.shape[1]))
        h = base.motion_in(x.transpose(1, 2)).transpose(1, 2)
        gates = torch.sigmoid(self.res_scales)
        for i, (main, ctrl) in enumerate(zip(base.blocks, self.control_blocks, strict=True)):
            h = main(h, c_a, c_u)
            h = h + gates[i] * ctrl(h, c_ctrl, c_u)
        return self.control_final(h, c_ctrl)


@dataclass(frozen=True)
class StreamDims:
    """What :class:`~proact.motion.streaming.StreamingGenerator` reads of a network's config."""

    max_len: int
    motion_dim: int
    audio_dim: int  # agent + user


class OfficialFlowNet(_ReleaseAudioNet):
    """The released audio model in proact's velocity convention, ``net(x, t, audio, prefix_len)``
    with flow time t in [0, 1] (B,) or a scalar, so that proact's BackboneModule, samplers and
    ``load_model`` drive it like a DiT (``model=official``). Same weights and state_dict as
    :class:`OfficialGestureNet`.

    The step is round(t (n_timestep - 1)) as in the release's sampler, the dialogue state a
    fixed ``state`` for every frame. ``prefix_len`` is accepted and not read: the released
    network has no clean-prefix flag; a known prefix reaches it only by the sampler clamping
    those frames (their streaming sampler writes the previous motion into the window the same way).
    """

    #: False: :meth:`velocity_fn` runs the plain forward at every call (the reference the
    #: prepared velocity is measured and tested against)
    prepared: bool = True

    def __init__(self, cfg: OfficialConfig, state: int) -> None:
        super().__init__(cfg)
        if state is None or int(state) not in (0, 1, 2):
            raise ConfigError(f"official model: state must be 0, 1 or 2, got {state}")
        self.state = int(state)

    def forward(
        self, x: Tensor, t: Tensor | float, audio: Tensor, prefix_len: int | Tensor | None = None
    ) -> Tensor:
        B = x.shape[0]
        steps = self.flow_steps(t, B, x.device)
        return self.release_forward(x, steps, audio, self.states(B, x.device))

    def flow_steps(self, t: Tensor | float, batch: int, device: torch.device) -> Tensor:
        """Flow times t (batch,), (1,) or a scalar -> the release's integer steps
        round(t (n_timestep - 1)), clamped to the grid."""
        t = torch.as_tensor(t, dtype=torch.float32, device=device).reshape(-1).expand(batch)
        n = self.cfg.n_timestep
        return torch.round(t.float() * (n - 1)).long().clamp(0, n - 1)

    def states(self, batch: int, device: torch.device) -> Tensor:
        return torch.full((batch,), self.state, dtype=torch.long, device=device)

    @property
    def stream_cfg(self) -> StreamDims:
        return StreamDims(self.cfg.max_len, self.cfg.motion_dim, 2 * self.cfg.stream_dim)

    def velocity_fn(self, audio: Tensor) -> PreparedOfficialVelocity | Callable[..., Tensor]:
        """v(x, t, prefix_len=None) on this chunk's audio, what proact's samplers call: the
        same maths as ``self(x, t, audio)`` with the per-window work done once
        (:class:`~proact.motion.official.fast.PreparedOfficialVelocity`)."""
        from proact.motion.official.fast import PreparedOfficialVelocity

        if not self.prepared:  # the plain forward per call, to measure and test the prepared one against
            return lambda x, t, prefix_len=None: self(x, t, audio)
        return PreparedOfficialVelocity(self, audio)


def build_official_net(config: dict, flow: bool = False, state: int | None = None) -> nn.Module:
    """Hydra/``model.pt`` entry point: ``{"_target_": "proact.motion.official.build_official_net",
    "config": OfficialConfig fields}`` -> the audio model or, with ``controlnet``, the ControlNet;
    ``flow=True``: either network in proact's calling convention (:class:`OfficialFlowNet`, or
    :class:`~proact.motion.official.control.OfficialFlowControlNet` for the ControlNet), every
    frame under the dialogue ``state`` (configs/model/official.yaml, or the import's record)."""
    cfg = OfficialConfig.from_dict(config)
    if cfg.controlnet:
        if flow:
            from proact.motion.official.control import OfficialFlowControlNet

            return OfficialFlowControlNet(cfg, state)  # type: ignore[arg-type]
        return OfficialControlNet(cfg)
    return OfficialFlowNet(cfg, state) if flow else OfficialGestureNet(cfg)  # type: ignore[arg-type]
