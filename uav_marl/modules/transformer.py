"""The Multi-Agent Transformer (Wen et al., 2022) as a plain ``nn.Module`` on tensors.

Shapes: ``*B`` leading batch dimensions (any number), ``n`` agents, ``O`` observation width,
``A`` discrete actions, ``D = n_embd``.

Kept from the authors' implementation (``notes/mat-reference.md``):

- post-LayerNorm blocks (``LN(x + sublayer(x))``), GELU, MLP hidden width ``D``, no dropout;
- orthogonal init, bias 0, gain 0.01 except sqrt(2) for a Linear followed by GELU (the
  0.01 of the layers inside the blocks is ``block_gain``, an ablation);
- encoder on local observations only, no positional embedding, one value per agent;
- decoder input = shifted one-hot actions of width ``A + 1`` with a start token in slot 0;
- the decoder's second attention as the authors wrote it: *query = encoder output*,
  key = value = decoder stream, residual from the encoder output, causally masked.

Fixed or dropped:

- the dead ``state_encoder`` (fed zeros by the original) and the decoder's unused
  ``obs_encoder`` are not built, so no parameter sits in the optimiser without a gradient;
- autoregressive sampling does not rerun the whole decoder ``n`` times: each block caches
  the keys and values of earlier positions, so step ``i`` computes only position ``i``
  (``O(n)`` position updates instead of ``O(n^2)``), with the same numbers as the parallel
  teacher-forced pass;
- the Huber tail of the value loss lives in ``uav_marl.objectives`` and is correct there.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from uav_marl.checks import check_range

_GELU_GAIN = math.sqrt(2.0)
_OUT_GAIN = 0.01


def orthogonal_linear(d_in: int, d_out: int, gain: float, bias: bool = True) -> nn.Linear:
    """``nn.Linear(d_in, d_out)`` with orthogonal weights of ``gain`` and a zero bias."""
    layer = nn.Linear(d_in, d_out, bias=bias)
    nn.init.orthogonal_(layer.weight, gain=gain)
    if bias:
        nn.init.zeros_(layer.bias)
    return layer


def _head(d: int, d_out: int, norm: bool = True, hidden: bool = True) -> nn.Sequential:
    """Linear(D, D) -> GELU -> LN(D) -> Linear(D, d_out): the value and logit heads (an
    Identity in the LayerNorm's place without ``norm``; Linear(D, d_out) alone without
    ``hidden``)."""
    if not hidden:
        return nn.Sequential(orthogonal_linear(d, d_out, _OUT_GAIN))
    return nn.Sequential(
        orthogonal_linear(d, d, _GELU_GAIN),
        nn.GELU(),
        nn.LayerNorm(d) if norm else nn.Identity(),
        orthogonal_linear(d, d_out, _OUT_GAIN),
    )


def draw_actions(
    logp: torch.Tensor, *, deterministic: bool, generator: torch.Generator | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """``logp [*B, A]`` log-probabilities -> ``(action [*B] long, its log-prob [*B])``: the
    argmax, or one categorical draw per row."""
    if deterministic:
        action = logp.argmax(dim=-1)
    else:
        flat = logp.exp().reshape(-1, logp.shape[-1])
        action = torch.multinomial(flat, 1, generator=generator).view(logp.shape[:-1])
    return action, logp.gather(-1, action.unsqueeze(-1)).squeeze(-1)


def _feed_forward(
    y: torch.Tensor, mlp: nn.Module | None, norm: nn.Module | None, pre_norm: bool
) -> torch.Tensor:
    """A block's MLP sublayer on its stream ``y``: ``y + mlp(norm(y))`` (pre-LN) or
    ``norm(y + mlp(y))`` (post-LN); ``y`` itself without an MLP (attention-only blocks)."""
    if mlp is None:
        return y
    return y + mlp(norm(y)) if pre_norm else norm(y + mlp(y))


def _mlp(d: int, gain: float) -> nn.Sequential:
    return nn.Sequential(
        orthogonal_linear(d, d, _GELU_GAIN), nn.GELU(), orthogonal_linear(d, d, gain)
    )


class _Attention(nn.Module):
    """Multi-head attention with separate Q, K, V and output projections (all of orthogonal
    ``gain``, the authors' 0.01)."""

    def __init__(self, n_embd: int, n_head: int, gain: float = _OUT_GAIN):
        super().__init__()
        if n_embd % n_head:
            raise ValueError(f"n_embd ({n_embd}) must be divisible by n_head ({n_head})")
        self.n_head = n_head
        self.query = orthogonal_linear(n_embd, n_embd, gain)
        self.key = orthogonal_linear(n_embd, n_embd, gain)
        self.value = orthogonal_linear(n_embd, n_embd, gain)
        self.proj = orthogonal_linear(n_embd, n_embd, gain)

    def _split(self, x: torch.Tensor) -> torch.Tensor:
        """``[B, L, D]`` -> ``[B, h, L, D / h]``."""
        b, length, d = x.shape
        return x.view(b, length, self.n_head, d // self.n_head).transpose(1, 2)

    def keys_values(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``[B, L, D]`` -> keys and values, each ``[B, h, L, D / h]``."""
        return self._split(self.key(x)), self._split(self.value(x))

    def attend(
        self, query: torch.Tensor, keys: torch.Tensor, values: torch.Tensor, causal: bool
    ) -> torch.Tensor:
        """``query [B, Lq, D]`` over ``keys/values [B, h, Lk, D/h]`` -> ``[B, Lq, D]``."""
        q = self._split(self.query(query))
        out = F.scaled_dot_product_attention(q, keys, values, is_causal=causal)
        b, _, length, _ = out.shape
        return self.proj(out.transpose(1, 2).reshape(b, length, -1))

    def forward(self, query: torch.Tensor, kv: torch.Tensor, causal: bool) -> torch.Tensor:
        return self.attend(query, *self.keys_values(kv), causal=causal)


class _EncodeBlock(nn.Module):
    """Self-attention over the agents (``local``: each agent attends to itself only), then MLP
    (none without ``mlp``: attention-only)."""

    def __init__(
        self,
        n_embd: int,
        n_head: int,
        local: bool = False,
        gain: float = _OUT_GAIN,
        pre_norm: bool = False,
        mlp: bool = True,
    ):
        super().__init__()
        self.attn = _Attention(n_embd, n_head, gain)
        self.ln1 = nn.LayerNorm(n_embd)
        self.ln2 = nn.LayerNorm(n_embd) if mlp else None
        self.mlp = _mlp(n_embd, gain) if mlp else None
        self.local, self.pre_norm = local, pre_norm
        if local:  # queries and keys have nothing to choose between: not built
            self.attn.query = self.attn.key = None

    def _attend(self, x: torch.Tensor) -> torch.Tensor:
        if self.local:  # attention over one key is that key's value: the value projection
            return self.attn.proj(self.attn.value(x))
        return self.attn(x, x, causal=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # pre-LN: x + f(LN(x)), the stream itself is never normalised; post-LN: LN(x + f(x)).
        pre = self.pre_norm
        x = x + self._attend(self.ln1(x)) if pre else self.ln1(x + self._attend(x))
        return _feed_forward(x, self.mlp, self.ln2, pre)


class _DecodeBlock(nn.Module):
    """Causal self-attention, then encoder-queried causal attention, then MLP (none without
    ``mlp``)."""

    def __init__(
        self,
        n_embd: int,
        n_head: int,
        gain: float = _OUT_GAIN,
        pre_norm: bool = False,
        mlp: bool = True,
    ):
        super().__init__()
        self.self_attn = _Attention(n_embd, n_head, gain)
        self.cross_attn = _Attention(n_embd, n_head, gain)
        self.ln1, self.ln2 = nn.LayerNorm(n_embd), nn.LayerNorm(n_embd)
        self.ln3 = nn.LayerNorm(n_embd) if mlp else None
        self.mlp = _mlp(n_embd, gain) if mlp else None
        self.pre_norm = pre_norm

    def _feed_forward(self, y: torch.Tensor) -> torch.Tensor:
        """The MLP sublayer on the cross-attention's output ``y`` (post-LN: ``y`` is
        already normalised)."""
        return _feed_forward(y, self.mlp, self.ln3, self.pre_norm)

    def forward(self, x: torch.Tensor, rep: torch.Tensor) -> torch.Tensor:
        """Parallel pass. ``x``, ``rep``: ``[B, n, D]`` -> ``[B, n, D]``."""
        if self.pre_norm:
            h = self.ln1(x)
            x = x + self.self_attn(h, h, causal=True)
            return self._feed_forward(rep + self.cross_attn(rep, self.ln2(x), causal=True))
        x = self.ln1(x + self.self_attn(x, x, causal=True))
        return self._feed_forward(self.ln2(rep + self.cross_attn(rep, x, causal=True)))

    def step(
        self, x_i: torch.Tensor, rep_i: torch.Tensor, cache: list[torch.Tensor], i: int
    ) -> torch.Tensor:
        """Position ``i`` only, given the cached keys/values of positions ``< i``.

        Args:
            x_i, rep_i: ``[B, 1, D]``.
            cache: four ``[B, h, n, D/h]`` buffers (self K, self V, cross K, cross V),
                written in place at position ``i``.
        """
        self_k, self_v, cross_k, cross_v = cache
        pre = self.pre_norm
        h_in = self.ln1(x_i) if pre else x_i
        k, v = self.self_attn.keys_values(h_in)
        self_k[:, :, i : i + 1], self_v[:, :, i : i + 1] = k, v
        h = x_i + self.self_attn.attend(h_in, self_k[:, :, : i + 1], self_v[:, :, : i + 1], False)
        kv_in = self.ln2(h) if pre else self.ln1(h)
        k, v = self.cross_attn.keys_values(kv_in)
        cross_k[:, :, i : i + 1], cross_v[:, :, i : i + 1] = k, v
        y = rep_i + self.cross_attn.attend(
            rep_i, cross_k[:, :, : i + 1], cross_v[:, :, : i + 1], False
        )
        return self._feed_forward(y if pre else self.ln2(y))


class MultiAgentTransformer(nn.Module):
    """Encoder-decoder MAT over the agent axis.

    Args:
        obs_dim: per-agent observation width O.
        n_actions: number of discrete actions A.
        n_agents: number of agents n (the sequence length).
        n_embd: embedding width D (authors: 64).
        n_head: attention heads (authors: 1).
        n_block: encoder and decoder blocks each (authors: 1).
        autoregressive: False feeds the start token at every decoder position, so agent
            ``i``'s action distribution depends on the observations only, not on the actions
            of agents ``< i`` (an ablation of the autoregression; the authors': True).
        value_head: build the encoder's per-agent value head (the authors' critic); False
            when a separate critic is used (:meth:`encode` then returns no value).
        encoder_attention: False makes each agent's encoding its own observation's alone
            (every agent attends to itself only): with ``autoregressive=False`` a
            decentralised policy, the MAT network in MAPPO's actor's place (an ablation).
        block_gain: the orthogonal gain of every Linear inside the blocks that the authors
            start at 0.01 (attention Q, K, V and output projections, each MLP's second layer;
            each block then starts as the identity on its residual stream); 1 starts those
            layers at full scale (an ablation). The heads' output layers stay at 0.01.
        pre_norm: pre-LayerNorm blocks (``x + f(LN(x))``, the stream normalised once after
            the last encoder block and before the logit head) instead of the authors'
            post-LN ``LN(x + f(x))`` (an ablation). The decoder's second attention keeps the
            authors' form: query and residual from the encoder output, keys and values from
            the (normalised) decoder stream.
        head_norm: the LayerNorm between each head's hidden layer and its output layer (the
            authors'); without it a state's logits can grow with its features' norm instead
            of only with their direction (an ablation).
        head_hidden: the heads' hidden layer (the authors'); False makes each head one
            Linear on the (normalised) stream, a shallower network (an ablation).
        block_mlp: each block's MLP sublayer (the authors'); False gives attention-only
            blocks, a shallower network (an ablation).
    """

    def __init__(
        self,
        obs_dim: int,
        n_actions: int,
        n_agents: int,
        *,
        n_embd: int = 64,
        n_head: int = 1,
        n_block: int = 1,
        autoregressive: bool = True,
        value_head: bool = True,
        encoder_attention: bool = True,
        block_gain: float = _OUT_GAIN,
        pre_norm: bool = False,
        head_norm: bool = True,
        head_hidden: bool = True,
        block_mlp: bool = True,
    ):
        super().__init__()
        check_range("block_gain", block_gain, 0, low_open=True)
        for name, value in (
            ("obs_dim", obs_dim),
            ("n_actions", n_actions),
            ("n_agents", n_agents),
            ("n_embd", n_embd),
            ("n_head", n_head),
            ("n_block", n_block),
        ):
            check_range(name, value, 1, integer=True)
        self.obs_dim, self.n_actions, self.n_agents = obs_dim, n_actions, n_agents
        self.n_embd, self.n_head = n_embd, n_head
        self.autoregressive = bool(autoregressive)
        self.pre_norm = bool(pre_norm)
        # Encoder.
        self.obs_embedding = nn.Sequential(
            nn.LayerNorm(obs_dim), orthogonal_linear(obs_dim, n_embd, _GELU_GAIN), nn.GELU()
        )
        self.encoder_ln = nn.LayerNorm(n_embd)
        self.encoder_blocks = nn.ModuleList(
            _EncodeBlock(
                n_embd,
                n_head,
                local=not encoder_attention,
                gain=block_gain,
                pre_norm=pre_norm,
                mlp=block_mlp,
            )
            for _ in range(n_block)
        )
        self.value_head = _head(n_embd, 1, head_norm, head_hidden) if value_head else None
        # Decoder.
        self.action_embedding = nn.Sequential(
            orthogonal_linear(n_actions + 1, n_embd, _GELU_GAIN, bias=False), nn.GELU()
        )
        self.decoder_ln = nn.LayerNorm(n_embd)
        self.decoder_blocks = nn.ModuleList(
            _DecodeBlock(n_embd, n_head, block_gain, pre_norm, block_mlp) for _ in range(n_block)
        )
        self.logit_head = _head(n_embd, n_actions, head_norm, head_hidden)

    # -------------------------------------------------------------- shape helpers
    def _flat(self, x: torch.Tensor, trailing: int) -> tuple[torch.Tensor, torch.Size]:
        batch = x.shape[: x.ndim - trailing]
        return x.reshape(-1, *x.shape[x.ndim - trailing :]), batch

    def _check_obs(self, obs: torch.Tensor) -> None:
        if obs.ndim < 2 or obs.shape[-2:] != (self.n_agents, self.obs_dim):
            raise ValueError(
                f"observation must have shape [*B, {self.n_agents}, {self.obs_dim}], "
                f"got {tuple(obs.shape)}"
            )

    # -------------------------------------------------------------- encoder
    def encode(self, obs: torch.Tensor) -> tuple[torch.Tensor | None, torch.Tensor]:
        """``obs [*B, n, O]`` -> ``(value [*B, n, 1], obs_rep [*B, n, D])`` (value None
        without a value head)."""
        self._check_obs(obs)
        flat, batch = self._flat(obs, 2)
        x = self.obs_embedding(flat)
        x = x if self.pre_norm else self.encoder_ln(x)
        for block in self.encoder_blocks:
            x = block(x)
        x = self.encoder_ln(x) if self.pre_norm else x  # pre-LN: normalised after the blocks
        rep = x.view(*batch, self.n_agents, -1)
        if self.value_head is None:
            return None, rep
        return self.value_head(x).view(*batch, self.n_agents, 1), rep

    # -------------------------------------------------------------- decoder
    def shifted_actions(self, action: torch.Tensor) -> torch.Tensor:
        """``action [*B, n]`` -> decoder input ``[*B, n, A + 1]``.

        Position 0 is the start token (a 1 in slot 0); position ``i >= 1`` is
        ``[0, onehot(a_{i-1})]`` (the start token too without ``autoregressive``).
        """
        if not self.autoregressive:
            start = torch.zeros(
                (*action.shape, self.n_actions + 1), dtype=torch.float32, device=action.device
            )
            start[..., 0] = 1.0
            return start
        one_hot = F.one_hot(action[..., :-1].long(), self.n_actions).to(torch.float32)
        start = one_hot.new_zeros((*action.shape[:-1], 1, self.n_actions + 1))
        start[..., 0, 0] = 1.0
        return torch.cat([start, F.pad(one_hot, (1, 0))], dim=-2)

    def decode(self, obs_rep: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Teacher-forced logits of every agent in one pass.

        Args:
            obs_rep: ``[*B, n, D]`` encoder output.
            action: ``[*B, n]`` integer actions (agent ``i``'s logits see actions ``< i``).

        Returns:
            ``[*B, n, A]`` logits.
        """
        rep, batch = self._flat(obs_rep, 2)
        x = self._embed_actions(self.shifted_actions(action.reshape(-1, self.n_agents)))
        for block in self.decoder_blocks:
            x = block(x, rep)
        return self._logits(x).view(*batch, self.n_agents, self.n_actions)

    def _embed_actions(self, tokens: torch.Tensor) -> torch.Tensor:
        """``[B, L, A + 1]`` decoder input -> ``[B, L, D]`` stream (normalised first, post-LN)."""
        x = self.action_embedding(tokens)
        return x if self.pre_norm else self.decoder_ln(x)

    def _logits(self, x: torch.Tensor) -> torch.Tensor:
        """``[B, L, D]`` decoder output -> logits (normalised first, pre-LN)."""
        return self.logit_head(self.decoder_ln(x) if self.pre_norm else x)

    def forward(
        self, obs: torch.Tensor, action: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """``obs [*B, n, O]``, ``action [*B, n]`` -> ``(logits [*B, n, A], value [*B, n, 1])``
        (value None without a value head)."""
        value, rep = self.encode(obs)
        return self.decode(rep, action), value

    @torch.no_grad()
    def sample(
        self,
        obs_rep: torch.Tensor,
        *,
        deterministic: bool = False,
        generator: torch.Generator | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Decode actions agent after agent, agent ``i`` conditioned on actions ``< i``.

        Keys/values of earlier positions are cached per block, so position ``i`` is the only
        one computed at step ``i``.

        Args:
            obs_rep: ``[*B, n, D]`` encoder output.
            deterministic: argmax instead of sampling.
            generator: optional RNG for sampling.

        Returns:
            ``(action [*B, n] long, log_prob [*B, n])``.
        """
        rep, batch = self._flat(obs_rep, 2)
        b, n, d = rep.shape
        head_dim = d // self.n_head
        caches = [
            [rep.new_empty(b, self.n_head, n, head_dim) for _ in range(4)]
            for _ in self.decoder_blocks
        ]
        token = rep.new_zeros(b, 1, self.n_actions + 1)
        token[:, 0, 0] = 1.0
        actions = torch.empty(b, n, dtype=torch.long, device=rep.device)
        log_probs = rep.new_empty(b, n)
        for i in range(n):  # the autoregression itself: one position per agent
            x = self._embed_actions(token)
            rep_i = rep[:, i : i + 1]
            for block, cache in zip(self.decoder_blocks, caches, strict=True):
                x = block.step(x, rep_i, cache, i)
            logp = torch.log_softmax(self._logits(x)[:, 0], dim=-1)  # [b, A]
            a, log_probs[:, i] = draw_actions(
                logp, deterministic=deterministic, generator=generator
            )
            actions[:, i] = a
            if self.autoregressive:
                token = F.pad(F.one_hot(a, self.n_actions).to(rep.dtype), (1, 0)).unsqueeze(1)
        return actions.view(*batch, n), log_probs.view(*batch, n)
