"""The cross-entropy method over open-loop action sequences of the whole swarm.

For each episode (a landmark layout) the planner keeps a categorical distribution over the
five actions per step and UAV, ``probs [E, T, n, 5]``. Each iteration it samples
``population - 1`` sequences per episode from it, adds the best sequence seen so far, and
rolls all ``E * population`` of them out at once in one batched :class:`UavSwarmEnv` reset
to the episodes' layouts (the env is deterministic after its reset, so a sequence's return
is exact and replaying it reproduces it). The distribution is refitted to the ``elites``
best candidates of its episode and smoothed with the old one (``smoothing`` of the old kept).

``init="relay"`` starts from the scripted relay's own sequence on each episode: that
sequence is the first best, and the best is always a candidate, so the plan never returns
less than the relay on any episode; its distribution puts ``init_confidence`` on the relay's
action at every step and UAV. ``init="uniform"`` starts from uniform probabilities.

Batched tensor code throughout: the only Python loops are over the iterations and the
``T`` steps of a rollout (the env's own step), never over episodes, candidates or UAVs.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import torch

from uav_marl.checks import check_range
from uav_marl.envs import RelayPolicy, UavSwarmEnv
from uav_marl.envs.dynamics import N_ACTIONS

ACTION_KEY = ("agents", "action")
REWARD_KEY = ("next", "agents", "reward")
INITS = ("relay", "uniform")


@dataclass
class PlannerConfig:
    """The planner's keys (``conf/planner/cem.yaml``)."""

    population: int = 256  # candidate sequences per episode and iteration
    elites: int = 25  # the best candidates the distribution is refitted to
    iterations: int = 100
    smoothing: float = 0.5  # weight of the old distribution in each refit
    init: str = "relay"  # "relay": its sequence first; "uniform"
    init_confidence: float = 0.5  # probability of the relay's action at the start
    seed: int = 0

    def check(self) -> None:
        check_range("planner.population", self.population, 2, integer=True)
        check_range("planner.elites", self.elites, 1, self.population, integer=True)
        check_range("planner.iterations", self.iterations, 0, integer=True)
        check_range("planner.smoothing", self.smoothing, 0, 1, high_open=True)
        check_range("planner.init_confidence", self.init_confidence, 0, 1)
        if self.init not in INITS:
            raise ValueError(f"planner.init must be one of {list(INITS)}, got {self.init!r}")
        if self.init == "uniform" and self.iterations < 1:
            raise ValueError(
                "planner.iterations must be >= 1 with planner.init=uniform (no plan before "
                f"the first iteration), got {self.iterations}"
            )


@dataclass
class PlanResult:
    """What :func:`plan_episodes` found, per episode ``E``.

    Attributes:
        actions: the best sequence ``[E, T, n]`` (int64 action indices).
        returns: its team return ``[E]`` (the sum over UAVs and steps of the reward).
        init_returns: the return of the starting sequence ``[E]`` (the relay's with
            ``init="relay"``; NaN for ``"uniform"``).
        curve: the best return so far after each iteration ``[iterations + 1, E]`` (row 0:
            the start).
        candidates: sequences rolled out in all.
    """

    actions: torch.Tensor
    returns: torch.Tensor
    init_returns: torch.Tensor
    curve: torch.Tensor
    candidates: int
    config: dict = field(default_factory=dict)


def _env(env_kwargs: dict, num_envs: int, device) -> UavSwarmEnv:
    kwargs = {**env_kwargs, "check_actions": False}  # the planner's own draws are in range
    return UavSwarmEnv(num_envs=num_envs, device=device, **kwargs)


def sequence_returns(
    env_kwargs: dict, landmarks: torch.Tensor, actions: torch.Tensor, *, device="cpu"
) -> torch.Tensor:
    """Team returns ``[B]`` of open-loop sequences ``actions [B, T, n]`` flown from the BS
    with the landmarks ``[B, m, 2]``: one batched env of ``B`` swarms, ``T`` steps."""
    return _rollout_returns(_env(env_kwargs, actions.shape[0], device), landmarks, actions)


def _rollout_returns(env: UavSwarmEnv, landmarks: torch.Tensor, actions: torch.Tensor):
    """:func:`sequence_returns` in a given env of ``B`` swarms (reset here)."""
    b, steps, _ = actions.shape
    device = env.device
    td = env.reset_with_landmarks(landmarks)
    total = torch.zeros(b, device=device)
    for t in range(steps):
        td.set(ACTION_KEY, actions[:, t])
        td = env.step(td)
        total += td.get(REWARD_KEY).sum((-2, -1))
        td = td.get("next")
    return total


def relay_sequences(env_kwargs: dict, landmarks: torch.Tensor, steps: int, *, device="cpu"):
    """The scripted relay's actions ``[E, T, n]`` on each layout and their returns ``[E]``."""
    env = _env(env_kwargs, landmarks.shape[0], device)
    relay = RelayPolicy(env)
    td = env.reset_with_landmarks(landmarks)
    actions, total = [], torch.zeros(landmarks.shape[0], device=device)
    for _ in range(steps):
        td = relay(td)
        actions.append(td.get(ACTION_KEY).clone())
        td = env.step(td)
        total += td.get(REWARD_KEY).sum((-2, -1))
        td = td.get("next")
    return torch.stack(actions, 1), total


@torch.no_grad()
def plan_episodes(
    env_kwargs: dict,
    landmarks: torch.Tensor,
    config: PlannerConfig | None = None,
    *,
    device="cpu",
    progress=None,
) -> PlanResult:
    """Plan every episode of ``landmarks [E, m, 2]`` at once.

    Args:
        env_kwargs: :class:`UavSwarmEnv` keywords (an ``EnvConfig`` as a dict), the episode
            length among them (``max_steps``).
        landmarks: the layouts ``[E, m, 2]``.
        config: the planner's keys (default :class:`PlannerConfig`).
        progress: called as ``progress(iteration, best_returns [E])`` after each iteration.
    """
    config = config or PlannerConfig()
    config.check()
    landmarks = torch.as_tensor(landmarks, dtype=torch.float32, device=device)
    episodes = landmarks.shape[0]
    steps = int(env_kwargs.get("max_steps", 100))
    n = int(env_kwargs.get("n_uavs", 6))
    pop, k = config.population, config.elites
    gen = torch.Generator(device=device).manual_seed(config.seed)
    if config.init == "relay":
        best, best_return = relay_sequences(env_kwargs, landmarks, steps, device=device)
        other = (1 - config.init_confidence) / (N_ACTIONS - 1)
        probs = torch.full((episodes, steps, n, N_ACTIONS), other, device=device)
        probs.scatter_(-1, best.unsqueeze(-1), config.init_confidence)
        init_return = best_return.clone()
    else:
        probs = torch.full((episodes, steps, n, N_ACTIONS), 1 / N_ACTIONS, device=device)
        best = torch.zeros(episodes, steps, n, dtype=torch.long, device=device)
        best_return = torch.full((episodes,), -torch.inf, device=device)
        init_return = torch.full((episodes,), torch.nan, device=device)
    layouts = landmarks.repeat_interleave(pop, 0)  # [E * P, m, 2], episode-major
    env = _env(env_kwargs, episodes * pop, device)  # built once, reset every iteration
    curve = [best_return.clone()]
    for iteration in range(config.iterations):
        flat = probs.reshape(-1, N_ACTIONS)
        drawn = torch.multinomial(flat, pop - 1, replacement=True, generator=gen)
        drawn = drawn.reshape(episodes, steps, n, pop - 1).permute(0, 3, 1, 2)
        candidates = torch.cat([best.unsqueeze(1), drawn], 1)  # [E, P, T, n]
        returns = _rollout_returns(env, layouts, candidates.reshape(-1, steps, n)).reshape(
            episodes, pop
        )
        if config.init == "uniform" and iteration == 0:
            returns[:, 0] = -torch.inf  # the placeholder best is not a plan yet
        top = returns.topk(k, dim=1).indices  # [E, k]
        elite = candidates.gather(1, top.view(episodes, k, 1, 1).expand(-1, -1, steps, n))
        fitted = torch.nn.functional.one_hot(elite, N_ACTIONS).float().mean(1)
        probs = config.smoothing * probs + (1 - config.smoothing) * fitted
        leader = returns.argmax(1)  # [E]
        improved = returns.gather(1, leader[:, None]).squeeze(1) > best_return
        winner = candidates[torch.arange(episodes, device=device), leader]
        best = torch.where(improved.view(-1, 1, 1), winner, best)
        best_return = torch.maximum(best_return, returns.max(1).values)
        curve.append(best_return.clone())
        if progress is not None:
            progress(iteration + 1, best_return)
    return PlanResult(
        actions=best,
        returns=best_return,
        init_returns=init_return,
        curve=torch.stack(curve),
        candidates=config.iterations * episodes * pop,
        config=asdict(config),
    )
