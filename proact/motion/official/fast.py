"""The released network's velocity with the work that does not depend on the solver state done
once: what :meth:`OfficialFlowNet.velocity_fn` returns to proact's samplers.

Per window (audio fixed, B x T frames): the audio embeddings a, u; each block's positional
projection p = PE[:T] W_p and the causal mask. Per solver step k (step s_k): e = e_{s_k} +
S[state], c_a = e + a, c_u = e + u, each block's modulation M_b = Linear(LN(SiLU([c_a, c_u]))),
then the blocks on x_t with M_b. At batch 1 without autograd the M_b of several steps are
computed together, one GEMM over steps x frames per block (the grid is known in advance and
M_b does not read x_t). Every operation is the plain forward's, in the same order, so
a step equals ``net(x, t_k, audio)`` (bit for bit in the tests on this machine's CPU).

Cached prefix (``prefix_len`` l >= 1, the samplers overwrite those frames before every call
and at the end): the final layer runs on the new frames only; the prefix rows of v are 0.

Across windows (batch 1, no autograd): M_b of frame j depends only on (s_k, the agent's audio
at j, the user's at j - 1, the state, the weights), so when a window's first m + 1 audio rows
equal the previous window's last m + 1 rows (overlap-and-cache streaming: m = l - 1) its
frames 1 ... m reuse the previous window's M_b rows instead of recomputing them (frame 0 takes
the learned u_0, not the user's audio, so it is always recomputed). The reuse is checked by
exact equality of those audio rows, the step grid, the state and the weights' version
counters; anything else recomputes. The network keeps one such tail per window shape. The reused rows come from a GEMM over another number of
rows, so they may differ from a fresh computation in the last bit (tested within 1e-5).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import torch
from torch import Tensor

from proact.errors import ConfigError

#: rows of one batched modulation GEMM (steps x frames): ~12 MB of (6 W) outputs per block at W = 512
GROUP_ROWS = 1024

if TYPE_CHECKING:
    from proact.motion.official.layers import ConformerBlock
    from proact.motion.official.model import OfficialFlowNet


@dataclass
class _TailCache:
    """The previous window's last m block-modulation rows per step: mods (S, depth, m, 6W)."""

    key: tuple
    audio_tail: Tensor  # (m + 1, 2A): the audio rows the next window must start with
    mods: Tensor
    complete: bool = False


def _blocks(net: OfficialFlowNet) -> list[ConformerBlock]:
    return cast("list[ConformerBlock]", list(net.blocks))


def _weights_key(net: OfficialFlowNet) -> tuple:
    params = [*net.time_embed.parameters(), net.state_embed, *net.audio_in.parameters(), net.user_start]
    for block in _blocks(net):
        params += [*block.mod_norm.parameters(), *block.mod.parameters()]
    return tuple(p._version for p in params) + tuple(p.data_ptr() for p in params)


class PreparedOfficialVelocity:
    """``v(x, t, prefix_len=None)`` and the samplers' grid interface (``bind_grid`` then
    ``step(x, k)``) for :class:`~proact.motion.official.model.OfficialFlowNet` on one window's
    audio (B, T, 2A); see the module docstring."""

    def __init__(self, net: OfficialFlowNet, audio: Tensor) -> None:
        cfg = net.cfg
        if audio.dim() != 3 or audio.shape[-1] != 2 * cfg.stream_dim or audio.shape[1] > cfg.max_len:
            raise ConfigError(
                f"official model: audio must be (B, <= {cfg.max_len}, {2 * cfg.stream_dim}), "
                f"got {tuple(audio.shape)}"
            )
        self.net, self.audio, self.blocks = net, audio, _blocks(net)
        B, T, _ = audio.shape
        self.a, self.u = net.audio_embedding(audio)
        self.pos = [block.attn.positions(T) for block in self.blocks]
        self.banned = self.blocks[0].attn.banned(T, audio.device)
        self.state = net.states(B, audio.device)
        self.steps: Tensor | None = None
        self.l, self.m, self.next_k = 0, 0, 0
        self.reuse: _TailCache | None = None
        self.store: _TailCache | None = None
        self.slot: tuple = ()
        self.batched = False
        self.group: tuple[int, int, list[Tensor]] | None = None  # steps [k0, k1) and their modulations

    def __call__(self, x: Tensor, t: Tensor | float, prefix_len: int | Tensor | None = None) -> Tensor:
        return self._velocity(x, self.net.flow_steps(t, x.shape[0], x.device), None)

    def bind_grid(
        self,
        ts: Tensor,
        prefix_len: int | None,
        key: Any = None,
        prefix: Tensor | None = None,
        times: Any = None,
    ) -> None:
        """Once per window: the grid's integer steps and, in streaming, the cross-window rows.
        ``key`` / ``prefix`` / ``times`` are the grid interface's; nothing here needs them."""
        self.steps = self.net.flow_steps(ts.reshape(-1), ts.numel(), ts.device)
        self.l, self.next_k = int(prefix_len or 0), 0
        self.m = self.l - 1 if self.l >= 2 and self.audio.shape[0] == 1 and not torch.is_grad_enabled() else 0
        self.reuse, self.store = None, None
        self.batched = self.audio.shape[0] == 1 and not torch.is_grad_enabled()
        self.group = None
        if self.m:
            self._bind_tail_cache()

    def _bind_tail_cache(self) -> None:
        net, m, T = self.net, self.m, self.audio.shape[1]
        assert self.steps is not None
        key = (
            tuple(self.steps.tolist()),
            int(net.state),
            self.a.dtype,
            self.a.device,
            m,
            T,
            _weights_key(net),
        )
        # one slot per window shape, so streams of other shapes on the same network keep theirs
        slots: dict[tuple, _TailCache] = net.__dict__.setdefault("_official_tails", {})
        self.slot = (m, T, self.a.dtype, self.a.device)
        old = slots.get(self.slot)
        if (
            old is not None
            and old.complete
            and old.key == key
            and torch.equal(old.audio_tail, self.audio[0, : m + 1])
        ):
            self.reuse = old
        W6 = 6 * net.cfg.width
        shape = (len(key[0]), len(net.blocks), m, W6)
        # the buffer is rewritten in place: reuse it only where that is allowed (an inference
        # tensor cannot be written outside inference mode)
        same = (
            old is not None
            and old.mods.shape == shape
            and old.mods.dtype == self.a.dtype
            and old.mods.is_inference() == torch.is_inference_mode_enabled()
        )
        mods = old.mods if same and old is not None else self.a.new_empty(shape)
        # written in place step by step (each slot is read before it is overwritten), valid
        # for the next window only once the last step has run
        self.store = _TailCache(key, self.audio[0, T - m - 1 :].clone(), mods)
        slots[self.slot] = self.store

    def step(self, x: Tensor, k: int) -> Tensor:
        self.begin_step(k)
        v = self._velocity(x, self.steps[k : k + 1].expand(x.shape[0]), k)  # type: ignore[index]
        self.end_step(k)
        return v

    def begin_step(self, k: int) -> None:
        """Before solver step k's modulations are read (:meth:`modulation`): an out-of-order
        step drops the cross-window tail, whose in-place store no longer holds one window."""
        assert self.steps is not None, "bind_grid() first"
        if k != self.next_k:
            if self.store is not None:
                self.net.__dict__["_official_tails"].pop(self.slot, None)
            self.reuse = self.store = self.group = None
        self.next_k = k + 1

    def end_step(self, k: int) -> None:
        """After step k: the tail store is valid for the next window once the last step ran."""
        assert self.steps is not None
        if self.store is not None and k == self.steps.numel() - 1:
            self.store.complete = True

    def modulation(self, i: int, c_a: Tensor, c_u: Tensor, k: int) -> Tensor:
        """Block i's modulation at solver step k (grouped over steps, tail rows reused), for a
        network that runs these blocks inside its own pass (the released ControlNet's base)."""
        return self._modulation(i, c_a, c_u, k)

    def _fresh_rows(self, t: Tensor) -> Tensor:
        """The frames whose modulation is computed (all, or frame 0 and m + 1 ... with reuse)."""
        m = self.m
        return t if self.reuse is None else torch.cat([t[:, :1], t[:, m + 1 :]], 1)

    def _fill_group(self, k0: int) -> None:
        """The modulations of steps k0 ... k0 + G - 1 for every block in one GEMM each over
        G x rows (G = GROUP_ROWS // rows): the weights stream through the cache once per G
        steps instead of once per step. Rows and arithmetic are the per-step ones."""
        assert self.steps is not None
        a, u = self._fresh_rows(self.a), self._fresh_rows(self.u)
        k1 = min(self.steps.numel(), k0 + max(1, GROUP_ROWS // a.shape[1]))
        e = torch.cat([self.net.step_embedding(self.steps[j : j + 1], self.state) for j in range(k0, k1)])
        c_a, c_u = e + a, e + u  # (G, rows, W)
        self.group = (k0, k1, [block.modulation(c_a, c_u) for block in self.blocks])

    def _modulation(self, i: int, c_a: Tensor, c_u: Tensor, k: int | None) -> Tensor:
        block, m = self.blocks[i], self.m
        if k is None:
            return block.modulation(c_a, c_u)
        if self.batched:
            if self.group is None or not self.group[0] <= k < self.group[1]:
                self._fill_group(k)
            assert self.group is not None
            fresh = self.group[2][i][k - self.group[0]][None]
        else:
            fresh = block.modulation(self._fresh_rows(c_a), self._fresh_rows(c_u))
        mod = (
            fresh
            if self.reuse is None
            else torch.cat([fresh[:, :1], self.reuse.mods[k, i][None], fresh[:, 1:]], 1)
        )
        if self.store is not None:
            self.store.mods[k, i] = mod[0, mod.shape[1] - m :]
        return mod

    def _velocity(self, x: Tensor, steps: Tensor, k: int | None) -> Tensor:
        net = self.net
        if x.shape[:2] != self.audio.shape[:2] or x.shape[-1] != net.cfg.motion_dim:
            raise ConfigError(
                f"official model: x {tuple(x.shape)} does not match the window's audio "
                f"{tuple(self.audio.shape)}"
            )
        x = x.to(self.a.dtype)
        e = net.step_embedding(steps, self.state)
        c_a, c_u = e + self.a, e + self.u
        h = net.motion_in(x.transpose(1, 2)).transpose(1, 2)
        for i, block in enumerate(self.blocks):
            h = block.modulated(h, self._modulation(i, c_a, c_u, k), self.pos[i], self.banned)
        l = self.l if k is not None else 0
        if not l:
            return net.final(h, c_a)
        v = x.new_zeros(x.shape)  # the sampler overwrites the cached prefix: its velocity is unused
        v[:, l:] = net.final(h[:, l:], c_a[:, l:])
        return v
