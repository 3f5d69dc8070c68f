"""``UavSwarmEnv``: the paper's UAV swarm as a batched TorchRL ``EnvBase``.

A swarm of ``n`` UAVs leaves a base station (BS) at the origin, reaches ``m`` landmarks and
keeps a multi-hop ad hoc network back to the BS (Karimata et al., 2024). Every quantity is a
tensor batched over ``num_envs`` environments; a step has no Python loop over environments
or UAVs. Conventions are those of ``DESIGN.md``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, OneHot, Unbounded
from torchrl.envs import EnvBase

from uav_marl.checks import check_range
from uav_marl.envs.dynamics import (
    action_directions,
    observation,
    on_ground,
    others_index,
    visited_by,
)
from uav_marl.envs.heuristics import (
    RELAY_SPACING,
    relay_plan,
    relay_slots,
)
from uav_marl.envs.links import LinkModel, make_link
from uav_marl.envs.rewards import CAPACITY_TERM, DELIVERY_TERM, VISIT_TERM, reward_terms
from uav_marl.envs.transition import transition


class UavSwarmEnv(EnvBase):
    """Batched multi-UAV ad hoc network environment.

    Each step: apply actions, integrate ``v <- v * velocity_decay + accel * dir * dt`` and
    ``p <- p + v * dt``, mark landmarks within ``visit_radius`` of a UAV as visited (they stay
    visited), then compute the rewards from the new state. Episodes are truncated after
    ``max_steps``.

    Keys (``B = num_envs``, ``n = n_uavs``, ``m = n_landmarks``):

    - ``("agents", "observation")`` ``[B, n, obs_dim]``, per UAV ``i``, in this order:
      own velocity (2), own position relative to the BS (2), landmark positions relative to
      the UAV (2m, landmark-major ``x, y``), landmark visited flags (m), positions of the
      other UAVs relative to the UAV (2(n-1)), velocities of the other UAVs relative to the
      UAV (2(n-1)), with ``agent_id=True`` a one-hot UAV index (n), and with
      ``time_feature=True`` the episode's elapsed share ``t / max_steps`` (1), with
      ``relay_slot_feature=True`` the scripted relay's slot of the UAV relative to it (2).
      Other UAVs come in index order, skipping ``i``.
      ``obs_dim = 4 + 3m + 4(n-1) (+ n) (+ 1) (+ 2)``.
    - ``("agents", "action")``: ``[B, n]`` int in ``0..4`` (``[B, n, 5]`` with
      ``one_hot_actions=True``); in the air (``dims=3``) ``0..6``, 5 up and 6 down.
    - ``("agents", "reward")`` ``[B, n, 1]``: ``w_l R_l + w_u R_u + w_c R_c + w_b R_b``, each
      UAV's own, or with ``shared_reward=True`` the team's mean of them for every UAV.
    - ``("agents", "reward_terms", k)`` ``[B, n, 1]`` for ``k`` in ``landmark``,
      ``separation``, ``connectivity``, ``base`` (then ``capacity``, ``visit``, ``delivery``
      when ``w_capacity``, ``w_visit``, ``w_delivery`` are not 0: :attr:`reward_term_names`):
      the unweighted terms of the current state.
    - State: ``("agents", "position")`` / ``("agents", "velocity")`` ``[B, n, D]`` (``D =
      dims``: ``x, y`` and in the air the altitude ``z``), ``"landmark_position"``
      ``[B, m, 2]`` (on the ground), ``"landmark_visited"`` ``[B, m]`` bool.

    In the air (``dims=3``) every vector of the observation has ``D = 3`` components (own
    velocity and position, so the altitude and the vertical speed; landmarks relative to the
    UAV, the ground below it included; the other UAVs): ``obs_dim = 2D + (D + 1)m +
    2D(n - 1) (+ n) (+ 1) (+ D)``.
    - Metrics: ``"connected"`` ``[B]`` bool (every UAV reaches the BS), ``"coverage"`` ``[B]``
      (fraction of landmarks visited), ``"n_flying"`` ``[B]`` (UAVs not at the BS).
    - ``"done"``, ``"terminated"`` (always false), ``"truncated"``: ``[B, 1]`` bool.

    Args:
        num_envs: batch size B.
        n_uavs: number of UAVs n (>= 1).
        n_landmarks: number of landmarks m (>= 1).
        l_wave: radio range L_wave (> 0).
        link: the link model (:mod:`uav_marl.envs.links`): which nodes are linked and how
            good each link is. A name of ``LINK_MODELS`` (``"unit_disc"``, the paper: linked
            iff closer than ``l_wave``; ``"sinr"``: path loss, noise and interference;
            ``"a2g"``: Al-Hourani's air-to-ground channel, for ``dims=3``), a
            mapping ``{"name": ..., **keywords}`` (a config's ``env.link``) or a
            ``LinkModel``; None: ``unit_disc``. R_c, R_u's spacing, the scripted relay, the
            routing metrics and the figures all ask it (:attr:`link`).
        limit: landmarks are uniform in ``[-limit, limit]^2`` (> 0).
        accel: acceleration magnitude a (> 0).
        velocity_decay: fraction of velocity kept each step, the paper's gamma, in (0, 1].
        dt: integration step (> 0).
        max_steps: episode length (>= 1).
        bs_radius: a UAV within this distance of the BS is at the BS (>= 0). Default 0.5:
            a UAV leaves the BS after a few steps of thrust under the MPE preset and after
            about 30 under the paper's actuation.
        visit_radius: a landmark within this distance of a UAV is visited (>= 0). Default
            0.5, the same scale as ``bs_radius``.
        w_landmark, w_separation: weights w_l and w_u.
        w_connectivity: w_c; None gives the paper's ``limit * (n + 1) / 2``.
        w_base: w_b; None gives the paper's ``l_wave``.
        w_capacity: weight of R_cap (``capacity``, not in the paper): minus the mean
            shortfall of each landmark's rate to the BS from ``capacity_rate``
            (:func:`~uav_marl.envs.rewards.capacity_reward`, in [-1, 0]). 0 (the default):
            the paper's reward, and the term is not computed.
        capacity_rate: the rate R_cap asks of each landmark, bit/s (> 0). Default 1e8
            (100 Mbit/s: a link of the default radio budget carries 49 Mbit/s at the full
            range and about 100 at 0.7 of it).
        w_visit: weight of R_v (``visit``, not in the paper; >= 0): the landmarks visited for the
            first time this step, so each landmark pays ``w_visit`` to every UAV once per
            episode (:func:`~uav_marl.envs.rewards.visit_reward`). 0 (the default): not
            computed.
        w_delivery: weight of R_d (``delivery``, not in the paper; >= 0): per step, the landmarks
            heard at the BS (served by their nearest UAV, within the link range of it, with
            a route to the BS; :func:`~uav_marl.envs.rewards.delivery_reward`). 0 (the
            default): not computed.
        delivery_rate: what R_d counts per landmark, bit/s (>= 0): 0 (the default) counts
            each heard landmark 1; a rate counts ``min(C_l, rate) / rate`` (under ``sinr``
            the rate falls with interference).
        shared_reward: False (the paper's text): each UAV gets its own reward (R_l and R_c
            are the same for all, R_u and R_b its own). True (MPE's cooperative scenarios):
            every UAV gets the team's *mean* reward, so the team return (the sum over UAVs)
            of any action sequence is the same either way. With own rewards a relay UAV
            pays ``w_b`` alone while every UAV gains from R_l, which can teach each UAV to
            stay home.
        agent_id: append a one-hot UAV index to each observation (MAT has no positional
            embedding; the index is how it tells agents apart).
        time_feature: append ``t / max_steps`` (0 at reset, 1 at the last step) to each
            observation, so a policy or critic can tell how long the episode has left: the
            env truncates at ``max_steps``, and a value that bootstraps in mid-episode (a
            rollout shorter than the episode) or an open-loop plan's timing need it. False
            (the default, the paper's observation) leaves it out.
        relay_slot_feature: append where the scripted relay would put the UAV now, relative to
            it (:func:`~uav_marl.envs.heuristics.relay_slots` at the relay's default spacing
            of the link model's chain range; a position feature, scaled as they are). A
            scripted feature, not the paper's observation: a policy that reads it is told the
            relay's plan, and every run with it says so in its label (docs/mission_imitation).
            False (the default) leaves it out.
        dims: 2 (the default: the paper's plane) or 3 (the air: altitude ``z`` bounded in
            ``[z_min, z_max]``, two more actions, up and down, under the same actuation; the
            BS and the landmarks on the ground; the UAVs start at the BS at ``z_min``; every
            distance is the 3-D one, and the link model says what a ground pair's counts:
            ``env/link=a2g`` is Al-Hourani's air-to-ground channel, docs/three_d.md).
        z_min, z_max: the altitude band in the air, env units: ``0 <= z_min < z_max``; a UAV
            that would leave it stops at its bound (its vertical speed zeroed). Ignored in
            the plane.
        normalize_observations: divide every position feature of the observation by
            ``limit`` and every velocity feature by the terminal speed
            (:meth:`observation_scale`), so that they are of order 1 like the flags and ids;
            False keeps world units. The state keys stay in world units either way.
        one_hot_actions: expect one-hot actions ``[B, n, 5]`` instead of indices.
        check_actions: validate every action (range, or one-hot-ness): one host sync per
            step on GPU; compiled, no sync, and a bad action raises a ``RuntimeError`` (from
            the graph) instead of a ``ValueError``.
        compile: (TorchRL's ``EnvBase`` keyword, taken by its metaclass) ``True`` or a dict
            of ``torch.compile`` arguments compiles ``step_and_maybe_reset`` (timings:
            ``benchmarks/README.md``, ``benchmarks/env_throughput.py --compile``).
        device: torch device of every tensor (default CPU).
        seed: seed of the env's own generator (None draws one).
    """

    def __init__(
        self,
        *,
        num_envs: int = 1,
        n_uavs: int = 6,
        n_landmarks: int = 2,
        l_wave: float = 5.0,
        link: str | Mapping | LinkModel | None = None,
        limit: float = 13.0,
        accel: float = 0.5,
        velocity_decay: float = 0.75,
        dt: float = 0.1,
        max_steps: int = 100,
        bs_radius: float = 0.5,
        visit_radius: float = 0.5,
        w_landmark: float = 1.0,
        w_separation: float = 1.0,
        w_connectivity: float | None = None,
        w_base: float | None = None,
        w_capacity: float = 0.0,
        capacity_rate: float = 1e8,
        w_visit: float = 0.0,
        w_delivery: float = 0.0,
        delivery_rate: float = 0.0,
        shared_reward: bool = False,
        agent_id: bool = True,
        time_feature: bool = False,
        relay_slot_feature: bool = False,
        dims: int = 2,
        z_min: float = 0.0,
        z_max: float = 3.0,
        normalize_observations: bool = False,
        one_hot_actions: bool = False,
        check_actions: bool = True,
        device: torch.device | str | None = None,
        seed: int | None = None,
    ):
        self.num_envs = check_range("num_envs", num_envs, 1, integer=True)
        self.n_uavs = check_range("n_uavs", n_uavs, 1, integer=True)
        self.n_landmarks = check_range("n_landmarks", n_landmarks, 1, integer=True)
        self.l_wave = check_range("l_wave", l_wave, 0, low_open=True)
        self.link = make_link(self.l_wave, link)
        self.limit = check_range("limit", limit, 0, low_open=True)
        self.accel = check_range("accel", accel, 0, low_open=True)
        self.velocity_decay = check_range("velocity_decay", velocity_decay, 0, 1, low_open=True)
        self.dt = check_range("dt", dt, 0, low_open=True)
        self.max_steps = check_range("max_steps", max_steps, 1, integer=True)
        self.bs_radius = check_range("bs_radius", bs_radius, 0)
        self.visit_radius = check_range("visit_radius", visit_radius, 0)
        n = self.n_uavs
        self.weights = {
            "landmark": check_range("w_landmark", w_landmark),
            "separation": check_range("w_separation", w_separation),
            "connectivity": self.limit * (n + 1) / 2
            if w_connectivity is None
            else check_range("w_connectivity", w_connectivity),
            "base": self.l_wave if w_base is None else check_range("w_base", w_base),
        }
        w_capacity = check_range("w_capacity", w_capacity)
        self.capacity_rate = check_range("capacity_rate", capacity_rate, 0, low_open=True)
        if w_capacity != 0:
            self.weights[CAPACITY_TERM] = w_capacity
        self._rate = self.capacity_rate if w_capacity != 0 else None  # None: no R_cap
        w_visit = check_range("w_visit", w_visit, 0)
        w_delivery = check_range("w_delivery", w_delivery, 0)
        self.delivery_rate = check_range("delivery_rate", delivery_rate, 0)
        if w_visit != 0:
            self.weights[VISIT_TERM] = w_visit
        if w_delivery != 0:
            self.weights[DELIVERY_TERM] = w_delivery
        self._visit = w_visit != 0
        self._delivery_rate = self.delivery_rate if w_delivery != 0 else None  # None: no R_d
        self.shared_reward = bool(shared_reward)
        self.agent_id = bool(agent_id)
        self.time_feature = bool(time_feature)
        self.relay_slot_feature = bool(relay_slot_feature)
        self.dims = int(check_range("dims", dims, 2, 3, integer=True))
        self.z_min = check_range("z_min", z_min, 0)
        self.z_max = check_range("z_max", z_max, self.z_min, low_open=True)
        self._altitude_bounds = (self.z_min, self.z_max) if self.dims == 3 else None
        self.normalize_observations = bool(normalize_observations)
        self.one_hot_actions = bool(one_hot_actions)
        self.check_actions = bool(check_actions)
        super().__init__(device=device or "cpu", batch_size=torch.Size([self.num_envs]))

        m, d = self.n_landmarks, self.dims
        self.obs_dim = 2 * d + (d + 1) * m + 2 * d * (n - 1) + (n if self.agent_id else 0)
        self.obs_dim += 1 if self.time_feature else 0
        self.obs_dim += d if self.relay_slot_feature else 0
        dev = self.device
        self._directions = torch.tensor(action_directions(d), device=dev)
        self.n_actions = len(self._directions)
        self._others = others_index(n, dev)
        self._agent_ids = torch.eye(n, device=dev) if self.agent_id else None
        self._obs_scale = self.observation_scale() if self.normalize_observations else None
        self._slot_plan = None
        if self.relay_slot_feature:
            self._slot_plan = relay_plan(self, RELAY_SPACING, "relay_slot_feature (leave it off)")
        self._make_specs()

        batch = (self.num_envs,)
        self._pos = self._home_positions()
        self._vel = torch.zeros(*batch, n, d, device=dev)
        self._landmarks = torch.zeros(*batch, m, 2, device=dev)
        self._visited = torch.zeros(*batch, m, dtype=torch.bool, device=dev)
        self._step_count = torch.zeros(*batch, dtype=torch.long, device=dev)
        # The step each env starts at on a full reset (stagger_starts); 0 by default.
        self._start_step = torch.zeros(*batch, dtype=torch.long, device=dev)
        self._layout: torch.Tensor | None = None
        self._landmark_range = self.limit
        self._set_seed(seed)

    def _home_positions(self) -> torch.Tensor:
        """``[B, n, D]``: every UAV at the BS (at ``z_min`` in the air)."""
        pos = torch.zeros(self.num_envs, self.n_uavs, self.dims, device=self.device)
        if self.dims == 3:
            pos[..., 2] = self.z_min
        return pos

    def observation_scale(self) -> tuple[float, float]:
        """``(position_scale, velocity_scale)`` of ``normalize_observations``: ``limit`` and
        the fastest speed a UAV can reach, the terminal speed ``accel dt / (1 - decay)``
        (``accel dt max_steps`` without decay)."""
        gain = self.accel * self.dt
        top_speed = (
            gain * self.max_steps
            if self.velocity_decay == 1.0
            else gain / (1.0 - self.velocity_decay)
        )
        return self.limit, top_speed

    @property
    def landmark_range(self) -> float:
        """Half-width of the square the next resets draw landmarks in, ``(0, limit]``
        (``limit`` unless changed, e.g. by a curriculum: ``uav_marl.training.curriculum``). Only the
        draw changes: the observation scale, the reward weights and the specs keep ``limit``."""
        return self._landmark_range

    @landmark_range.setter
    def landmark_range(self, value: float) -> None:
        self._landmark_range = check_range("landmark_range", value, 0, self.limit, low_open=True)

    # ------------------------------------------------------------------ multi-agent API
    @property
    def n_agents(self) -> int:
        return self.n_uavs

    @property
    def group_map(self) -> dict[str, list[str]]:
        return {"agents": [f"uav_{i}" for i in range(self.n_uavs)]}

    @property
    def reward_weights(self) -> Mapping[str, float]:
        """The weights (w_l, w_u, w_c, w_b, then w_capacity, w_visit, w_delivery when not 0)
        in use, keyed like the reward terms."""
        return dict(self.weights)

    @property
    def reward_term_names(self) -> tuple[str, ...]:
        """The reward terms this env computes: ``REWARD_TERMS``, then ``capacity``, ``visit``
        and ``delivery`` when their weights are not 0."""
        return tuple(self.weights)

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        b, n, m = self.num_envs, self.n_uavs, self.n_landmarks
        agents = (b, n)
        flag = lambda shape: Categorical(2, shape=shape, dtype=torch.bool, device=self.device)  # noqa: E731
        terms = Composite(
            {k: Unbounded(shape=(*agents, 1), device=self.device) for k in self.reward_term_names},
            shape=agents,
            device=self.device,
        )
        self.observation_spec = Composite(
            agents=Composite(
                observation=Unbounded(shape=(*agents, self.obs_dim), device=self.device),
                position=Unbounded(shape=(*agents, self.dims), device=self.device),
                velocity=Unbounded(shape=(*agents, self.dims), device=self.device),
                reward_terms=terms,
                shape=agents,
                device=self.device,
            ),
            landmark_position=Bounded(-self.limit, self.limit, shape=(b, m, 2), device=self.device),
            landmark_visited=flag((b, m)),
            connected=flag((b,)),
            coverage=Bounded(0.0, 1.0, shape=(b,), device=self.device),
            n_flying=Bounded(0, n, shape=(b,), dtype=torch.long, device=self.device),
            shape=(b,),
            device=self.device,
        )
        if self.one_hot_actions:
            action = OneHot(self.n_actions, shape=(*agents, self.n_actions), device=self.device)
        else:
            action = Categorical(self.n_actions, shape=agents, device=self.device)
        self.action_spec = Composite(
            agents=Composite(action=action, shape=agents, device=self.device),
            shape=(b,),
            device=self.device,
        )
        self.reward_spec = Composite(
            agents=Composite(
                reward=Unbounded(shape=(*agents, 1), device=self.device),
                shape=agents,
                device=self.device,
            ),
            shape=(b,),
            device=self.device,
        )
        self.done_spec = Composite(
            done=flag((b, 1)),
            terminated=flag((b, 1)),
            truncated=flag((b, 1)),
            shape=(b,),
            device=self.device,
        )

    # ------------------------------------------------------------------ dynamics
    def _set_seed(self, seed: int | None) -> None:
        if seed is None:
            seed = int(torch.randint(0, 2**62, (), generator=None).item())
        self._seed = int(seed)
        self.rng = torch.Generator(device=self.device)
        self.rng.manual_seed(self._seed)

    def reset_with_landmarks(self, landmark_position) -> TensorDictBase:
        """Reset every env with the landmarks given instead of random ones (a hand-built
        layout: tests, figures, case studies); later resets draw at random again.

        Args:
            landmark_position: ``[B, m, 2]`` (or ``[m, 2]``, the same layout in every env),
                anywhere in the plane (``limit`` bounds only the random draw).

        Returns:
            The reset TensorDict, as :meth:`reset` returns it.
        """
        with self.landmarks_at(landmark_position):
            return self.reset()

    @contextlib.contextmanager
    def landmarks_at(self, landmark_position):
        """Within the block, every reset (through any transforms around this env, e.g.
        ``TransformedEnv.reset()``) puts the landmarks at ``landmark_position`` ``[B, m, 2]``
        (or ``[m, 2]``) instead of the random ones: :meth:`reset_with_landmarks` for a
        transformed env (the generator advances as at any reset)."""
        layout = torch.as_tensor(landmark_position, dtype=torch.float32, device=self.device)
        b, m = self.num_envs, self.n_landmarks
        if layout.shape == (m, 2):
            layout = layout.expand(b, m, 2)
        if tuple(layout.shape) != (b, m, 2) or not bool(torch.isfinite(layout).all()):
            raise ValueError(
                f"landmark_position must be finite, of shape {(b, m, 2)} or {(m, 2)} "
                f"(num_envs, n_landmarks, 2), got {tuple(layout.shape)}"
            )
        self._layout = layout.clone()
        try:
            yield
        finally:
            self._layout = None

    @torch.no_grad()
    def open_loop_returns(self, actions: torch.Tensor) -> torch.Tensor:
        """Fly the action sequences ``actions [B, T, n]`` (indices) from the current state and
        return each swarm's team return ``[B]``: the sum over steps and UAVs of the reward
        that ``T`` calls of :meth:`step` would give, the same numbers bit for bit.

        The env's own transition without the observation and without TensorDicts (the
        planner's rollout, ``uav_marl.planning``; 1.6-1.7x faster than stepping). The state
        advances as under :meth:`step` (positions, visited flags, step counter); a sequence
        longer than the steps left in the episode is refused (no reset happens here).
        """
        if actions.ndim != 3 or tuple(actions.shape[::2]) != (self.num_envs, self.n_uavs):
            raise ValueError(
                f"actions must have shape [num_envs={self.num_envs}, T, n_uavs={self.n_uavs}], "
                f"got {tuple(actions.shape)}"
            )
        left = self.max_steps - int(self._step_count.max())
        if actions.shape[1] > left:
            raise ValueError(
                f"actions has {actions.shape[1]} steps, the episode has {left} left "
                f"(max_steps={self.max_steps}): reset first"
            )
        total = torch.zeros(self.num_envs, device=self.device)
        for t in range(actions.shape[1]):  # the env's own time loop
            total += self._advance(actions[:, t], observe=False)[1].sum(-1)
        return total

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        b, m = self.num_envs, self.n_landmarks
        # Draw for every env, keep the masked rows: no data-dependent shapes, no host sync.
        landmarks = (
            torch.rand(b, m, 2, generator=self.rng, device=self.device) * 2 - 1
        ) * self._landmark_range
        if self._layout is not None:
            landmarks = self._layout
        if mask is None:
            self._landmarks = landmarks
            self._pos = self._home_positions()
            self._vel = torch.zeros_like(self._vel)
            self._step_count = self._start_step.clone()
        else:
            keep = ~mask.reshape(b)
            k3 = keep.view(b, 1, 1)
            self._landmarks = torch.where(k3, self._landmarks, landmarks)
            self._pos = torch.where(k3, self._pos, self._home_positions())
            self._vel = torch.where(k3, self._vel, torch.zeros_like(self._vel))
            self._step_count = torch.where(keep, self._step_count, 0)
            reset_visited = self._visited & keep.view(b, 1)
        fresh_visited = self._newly_visited()
        self._visited = fresh_visited if mask is None else reset_visited | fresh_visited
        done = torch.zeros(b, 1, dtype=torch.bool, device=self.device)
        out = self._observe(
            reward_terms(
                self._pos,
                self._landmarks,
                self._visited,
                link=self.link,
                bs_radius=self.bs_radius,
                capacity_rate=self._rate,
                # Nothing is visited *by a step* at a reset: R_v is 0 there.
                newly_visited=torch.zeros_like(self._visited) if self._visit else None,
                delivery_rate=self._delivery_rate,
            )
        )
        out.update({"done": done, "terminated": done.clone(), "truncated": done.clone()})
        return out

    def stagger_starts(self) -> None:
        """Start env ``i`` of every later full reset at step ``i * max_steps // num_envs``
        (from the BS, as at step 0), so its first episode is that many steps short and every
        episode after it (each env's own resets) is whole. A training env's envs then run
        out of phase: a rollout shorter than an episode holds every phase of it, where
        synchronised envs give each batch one phase only (steps 0-49, then 50-99, ...).
        ``collector.stagger`` of ``uav-marl-train``; an evaluation env is never staggered."""
        self._start_step = (
            torch.arange(self.num_envs, device=self.device) * self.max_steps
        ) // self.num_envs

    CARRIED = ("_pos", "_vel", "_landmarks", "_visited", "_step_count")

    def carried_state(self) -> dict[str, torch.Tensor]:
        """The swarms' state between two steps, cloned: ``pos``/``vel`` ``[B, n, D]``,
        ``landmarks`` ``[B, m, 2]``, ``visited`` ``[B, m]``, ``step_count`` ``[B]``. With the
        generator's state (``rng.get_state()``) and the TensorDict a collector steps next, it
        is what a checkpoint needs to continue the very episodes a run was in."""
        return {name.lstrip("_"): getattr(self, name).clone() for name in self.CARRIED}

    def load_carried_state(self, state: dict[str, torch.Tensor]) -> None:
        """Restore a :meth:`carried_state` of an env of the same sizes."""
        for name in self.CARRIED:
            value = state[name.lstrip("_")]
            current = getattr(self, name)
            if value.shape != current.shape:
                raise ValueError(
                    f"carried state {name.lstrip('_')} has shape {tuple(value.shape)}, this env "
                    f"{tuple(current.shape)} (num_envs, n_uavs and n_landmarks must match)"
                )
            setattr(self, name, value.to(current.device, current.dtype).clone())

    def _newly_visited(self) -> torch.Tensor:
        """``[B, m]`` bool: landmarks some UAV visits right now (within ``visit_radius``, or
        as the link model counts a ground pair: :func:`~uav_marl.envs.dynamics.visited_by`)."""
        landmarks = on_ground(self._landmarks, self.dims)
        return visited_by(landmarks, self._pos, self.link, self.visit_radius)

    def _actions_to_directions(self, action: torch.Tensor) -> torch.Tensor:
        """``[B, n]`` indices (or ``[B, n, A]`` one-hot) -> ``[B, n, D]`` unit directions."""
        b, n, n_actions = self.num_envs, self.n_uavs, self.n_actions
        if self.one_hot_actions:
            expected = (b, n, n_actions)
            if tuple(action.shape) != expected:
                raise ValueError(
                    f"('agents', 'action') must be one-hot of shape {expected}, "
                    f"got {tuple(action.shape)}"
                )
            if self.check_actions:
                valid = ((action == 0) | (action == 1)).all() & (action.sum(-1) == 1).all()
                message = "('agents', 'action') must be one-hot: entries 0/1, exactly one 1 per UAV"
                if torch.compiler.is_compiling():  # as for indices below: no host sync
                    torch._assert_async(valid, message)
                elif not bool(valid):
                    raise ValueError(message)
            return action.to(self._directions.dtype) @ self._directions
        if tuple(action.shape) != (b, n):
            raise ValueError(
                f"('agents', 'action') must have shape {(b, n)} (one index in "
                f"0..{n_actions - 1} per UAV), "
                f"got {tuple(action.shape)}"
            )
        if action.dtype.is_floating_point or action.dtype == torch.bool:
            raise ValueError(
                f"('agents', 'action') must be an integer tensor, got dtype {action.dtype}"
            )
        if self.check_actions:
            bad = (action < 0) | (action >= n_actions)
            if torch.compiler.is_compiling():
                # No host sync (a graph break) in a compiled step: the graph itself raises a
                # RuntimeError on a bad action; the clamp only keeps the lookup in bounds until
                # the assertion runs, no clamped action is ever stepped.
                torch._assert_async(
                    ~bad.any(), f"('agents', 'action') must be in 0..{n_actions - 1}"
                )
                return self._directions[action.clamp(0, n_actions - 1)]
            if bool(bad.any()):
                raise ValueError(
                    f"('agents', 'action') must be in 0..{n_actions - 1}; got "
                    f"{sorted(set(action[bad].tolist()))}"
                )
        return self._directions[action]

    def _advance(self, action: torch.Tensor, observe: bool = True):
        """Apply ``action [B, n]`` to the state: ``(terms, reward [B, n], obs)`` of the new
        state (the reward shared when ``shared_reward``; obs None without ``observe``)."""
        direction = self._actions_to_directions(action)
        self._pos, self._vel, self._visited, terms, reward, obs = transition(
            self._pos,
            self._vel,
            direction,
            self._landmarks,
            self._visited,
            self._others,
            self._agent_ids,
            accel=self.accel,
            velocity_decay=self.velocity_decay,
            dt=self.dt,
            visit_radius=self.visit_radius,
            link=self.link,
            bs_radius=self.bs_radius,
            weights=tuple(self.weights.values()),
            obs_scale=self._obs_scale,
            altitude_bounds=self._altitude_bounds,
            capacity_rate=self._rate,
            visit=self._visit,
            delivery_rate=self._delivery_rate,
            observe=observe,
        )
        self._step_count = self._step_count + 1
        if self.shared_reward:
            reward = reward.mean(-1, keepdim=True).expand_as(reward)
        return terms, reward, obs

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        terms, reward, obs = self._advance(tensordict.get(("agents", "action")))
        out = self._observe(dict(zip(self.reward_term_names, terms, strict=True)), obs)
        out.set(("agents", "reward"), reward.unsqueeze(-1).contiguous())
        truncated = (self._step_count >= self.max_steps).unsqueeze(-1)
        out.update(
            {
                "done": truncated,
                "terminated": torch.zeros_like(truncated),
                "truncated": truncated.clone(),
            }
        )
        return out

    def observation_of(
        self,
        pos: torch.Tensor,
        vel: torch.Tensor,
        landmarks: torch.Tensor,
        visited: torch.Tensor,
        step_count: torch.Tensor | None = None,
        *,
        features: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """The observation ``[B', n, O]`` the env gives in any state, of any batch ``B'`` (the
        env's own is ``observation_of(its state)``; a teacher's fresh states use it too).

        Args:
            pos, vel: ``[B', n, D]``; landmarks: ``[B', m, 2]`` (as ``landmark_position``);
                visited: ``[B', m]`` bool; step_count: ``[B']`` long, the steps taken (the
                time feature; None: 0).
            features: the paper's features of that state when already computed (the
                transition's), else None.
        """
        b, n = pos.shape[0], self.n_uavs
        obs = features
        if obs is None:
            obs = observation(
                pos,
                vel,
                on_ground(landmarks, self.dims),
                visited,
                self._others,
                self._agent_ids,
                self._obs_scale,
            )
        if self.time_feature:  # the state's step, [B'] -> [B', n, 1]
            if step_count is None:
                step_count = torch.zeros(b, dtype=torch.long, device=pos.device)
            elapsed = (step_count.to(obs.dtype) / self.max_steps)[:, None, None]
            obs = torch.cat([obs, elapsed.expand(b, n, 1)], dim=-1)
        if self.relay_slot_feature:  # the relay's slot relative to each UAV, [B', n, D]
            slot = relay_slots(landmarks, visited, n, *self._slot_plan, positions=pos)
            slot = slot - pos
            if self._obs_scale is not None:
                slot = slot / self._obs_scale[0]
            obs = torch.cat([obs, slot], dim=-1)
        return obs

    def _observe(
        self, terms: Mapping[str, torch.Tensor], obs: torch.Tensor | None = None
    ) -> TensorDict:
        """Observation (computed unless given), state and metrics of the current state as an
        output TensorDict; ``terms`` are the unweighted reward terms ``[B, n]``."""
        b, n = self.num_envs, self.n_uavs
        pos, vel = self._pos, self._vel
        obs = self.observation_of(
            pos, vel, self._landmarks, self._visited, self._step_count, features=obs
        )
        agents = TensorDict(
            {
                "observation": obs,
                "position": pos,
                "velocity": vel,
                "reward_terms": {k: v.unsqueeze(-1).contiguous() for k, v in terms.items()},
            },
            batch_size=(b, n),
            device=self.device,
        )
        return TensorDict(
            {
                "agents": agents,
                "landmark_position": self._landmarks,
                "landmark_visited": self._visited,
                "connected": terms["connectivity"][:, 0] == 0,
                "coverage": self._visited.to(pos.dtype).mean(-1),
                "n_flying": (terms["base"] != 0).sum(-1),  # R_b = -1 exactly when flying
            },
            batch_size=(b,),
            device=self.device,
        )
