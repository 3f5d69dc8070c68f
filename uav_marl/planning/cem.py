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
action at every step and UAV. ``init="policy"`` does the same from sequences given by the
caller (``init_actions``, e.g. a learned policy's own greedy episodes: expert iteration,
``uav_marl.training.teaching.expert_iteration``), so the plan never returns less than that policy.
``init="uniform"`` starts from uniform probabilities.

``simplify_rounds`` (0: off) makes a plan *imitable*: CEM leaves random departures from its
starting sequence wherever they barely change the return, and a student fitted to the plan
must then learn noise. Each round tries, for every episode at once, to put back the starting
sequence's actions in one window of ``simplify_window`` steps of one UAV (every window and
UAV a candidate, all rolled out in one batched env), keeps every revert that returns no
less, all of them together when that returns no less too, else the best single one. A
revert is kept only when the return does not drop, so the guarantees above hold.

Two options, off by default (measured in ``docs/planning.md``, section Cost):
``elite_memory`` lets the last iteration's elites compete again with their known returns
(no rollout spent on them; every candidate is a fresh draw): a slower climb to a slightly
better plan on ``paper_mpe``. ``patience=k`` stops planning an episode once its best has not
improved for ``k`` iterations (its plan is final; the env is rebuilt for the episodes left),
so ``iterations`` becomes a cap and the run ends when every episode has converged in that
sense: the same return to 0.01% for a third of the cost there (8 episodes).

Batched tensor code throughout: the only Python loops are over the iterations and the
``T`` steps of a rollout (the env's own step), never over episodes, candidates or UAVs.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import torch

from uav_marl.checks import check_range
from uav_marl.envs import RelayPolicy, UavSwarmEnv
from uav_marl.envs.dynamics import N_ACTIONS, action_directions

ACTION_KEY = ("agents", "action")
REWARD_KEY = ("next", "agents", "reward")
INITS = ("relay", "policy", "uniform")
# Keys added after the plan cache's first version, at their neutral values (key_fields).
_LATER_KEYS = {"elite_memory": False, "patience": 0, "simplify_rounds": 0}


@dataclass
class PlannerConfig:
    """The planner's keys (``conf/planner/cem.yaml``)."""

    population: int = 256  # candidate sequences per episode and iteration
    elites: int = 25  # the best candidates the distribution is refitted to
    iterations: int = 100
    smoothing: float = 0.5  # weight of the old distribution in each refit
    init: str = "relay"  # "relay": its sequence first; "policy": given sequences; "uniform"
    init_confidence: float = 0.5  # probability of the starting sequence's action at the start
    elite_memory: bool = False  # the last elites compete again (known returns, no rollout)
    patience: int = 0  # stop planning an episode after this many iterations unimproved; 0: never
    # Rounds of putting the starting sequence's actions back wherever that costs no return
    # (window by window of simplify_window steps, UAV by UAV); 0: off.
    simplify_rounds: int = 0
    simplify_window: int = 10
    seed: int = 0

    def key_fields(self) -> dict:
        """The keys as the caches hash them: every key, except that the keys added after the
        cache's first version are left out at their neutral values (``elite_memory=False``,
        ``patience=0``), so plans made before those keys existed stay valid."""
        fields = asdict(self)
        for name, neutral in _LATER_KEYS.items():
            if fields[name] == neutral:
                del fields[name]
        if "simplify_rounds" not in fields:  # the window means nothing without rounds
            del fields["simplify_window"]
        return fields

    def check(self) -> None:
        check_range("planner.population", self.population, 2, integer=True)
        check_range("planner.elites", self.elites, 1, self.population, integer=True)
        check_range("planner.iterations", self.iterations, 0, integer=True)
        check_range("planner.smoothing", self.smoothing, 0, 1, high_open=True)
        check_range("planner.init_confidence", self.init_confidence, 0, 1)
        check_range("planner.patience", self.patience, 0, integer=True)
        check_range("planner.simplify_rounds", self.simplify_rounds, 0, integer=True)
        check_range("planner.simplify_window", self.simplify_window, 1, integer=True)
        if self.init not in INITS:
            raise ValueError(f"planner.init must be one of {list(INITS)}, got {self.init!r}")
        if self.init == "uniform" and self.simplify_rounds:
            raise ValueError(
                "planner.simplify_rounds puts a starting sequence's actions back: it needs "
                "planner.init=relay or policy, not uniform"
            )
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
            ``init="relay"``, the given sequences' with ``"policy"``; NaN for ``"uniform"``).
        curve: the best return so far after each iteration ``[iterations + 1, E]`` (row 0:
            the start).
        candidates: sequences rolled out in all (the simplification's included).
        seconds: how long the planning took (a plan read from the cache keeps the seconds
            it took when it was made: what a budget that uses it must count); NaN unknown.
    """

    actions: torch.Tensor
    returns: torch.Tensor
    init_returns: torch.Tensor
    curve: torch.Tensor
    candidates: int
    config: dict = field(default_factory=dict)
    seconds: float = float("nan")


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
    """:func:`sequence_returns` in a given env of ``B`` swarms (reset here; the env's
    observation-free rollout, the same returns as stepping it)."""
    env.reset_with_landmarks(landmarks)
    return env.open_loop_returns(actions)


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
    init_actions: torch.Tensor | None = None,
) -> PlanResult:
    """Plan every episode of ``landmarks [E, m, 2]`` at once.

    Args:
        env_kwargs: :class:`UavSwarmEnv` keywords (an ``EnvConfig`` as a dict), the episode
            length among them (``max_steps``).
        landmarks: the layouts ``[E, m, 2]``.
        config: the planner's keys (default :class:`PlannerConfig`).
        progress: called as ``progress(iteration, best_returns [E])`` after each iteration.
        init_actions: the starting sequences ``[E, T, n]`` of ``config.init="policy"``
            (and only then).
    """
    started = time.perf_counter()
    config = config or PlannerConfig()
    config.check()
    landmarks = torch.as_tensor(landmarks, dtype=torch.float32, device=device)
    episodes = landmarks.shape[0]
    steps = int(env_kwargs.get("max_steps", 100))
    n = int(env_kwargs.get("n_uavs", 6))
    n_actions = len(action_directions(int(env_kwargs.get("dims", 2))))  # 5, in the air 7
    pop, k = config.population, config.elites
    gen = torch.Generator(device=device).manual_seed(config.seed)
    memory = None  # with elite_memory: the last elites [E, k, T, n] and their returns [E, k]
    init_actions = check_init_actions(config, init_actions, (episodes, steps, n), device, n_actions)
    if config.init in ("relay", "policy"):
        if config.init == "relay":
            best, best_return = relay_sequences(env_kwargs, landmarks, steps, device=device)
        else:
            best = init_actions.clone()
            best_return = sequence_returns(env_kwargs, landmarks, best, device=device)
        start = best.clone()
        other = (1 - config.init_confidence) / (n_actions - 1)
        probs = torch.full((episodes, steps, n, n_actions), other, device=device)
        probs.scatter_(-1, best.unsqueeze(-1), config.init_confidence)
        init_return = best_return.clone()
        if config.elite_memory:
            memory = best.unsqueeze(1), best_return.unsqueeze(1)
    else:
        start = None
        probs = torch.full((episodes, steps, n, n_actions), 1 / n_actions, device=device)
        best = torch.zeros(episodes, steps, n, dtype=torch.long, device=device)
        best_return = torch.full((episodes,), -torch.inf, device=device)
        init_return = torch.full((episodes,), torch.nan, device=device)
    # Without elite_memory the best so far is rolled out again as candidate 0 of every
    # iteration; with it, the remembered elites compete with their known (exact) returns.
    fresh = pop if config.elite_memory else pop - 1
    stale = torch.zeros(episodes, dtype=torch.long, device=device)  # iterations unimproved
    active = torch.arange(episodes, device=device)  # the episodes still planned
    env, layouts = None, None  # built for the active episodes, rebuilt when fewer are left
    curve, candidates_total = [best_return.clone()], 0
    for iteration in range(config.iterations):
        if config.patience:
            active = (stale < config.patience).nonzero().squeeze(1)
        planned = active.numel()
        if planned:
            if env is None or env.num_envs != planned * pop:
                env = _env(env_kwargs, planned * pop, device)
                layouts = landmarks[active].repeat_interleave(pop, 0)  # episode-major
            flat = probs[active].reshape(-1, n_actions)
            drawn = torch.multinomial(flat, fresh, replacement=True, generator=gen)
            drawn = drawn.reshape(planned, steps, n, fresh).permute(0, 3, 1, 2)
            candidates = drawn if config.elite_memory else torch.cat([best[active, None], drawn], 1)
            returns = _rollout_returns(env, layouts, candidates.reshape(-1, steps, n))
            returns = returns.reshape(planned, pop)
            candidates_total += planned * pop
            if config.init == "uniform" and iteration == 0 and not config.elite_memory:
                returns[:, 0] = -torch.inf  # the placeholder best is not a plan yet
            pool, pool_returns = candidates, returns  # [planned, P(+M), T, n], [planned, P(+M)]
            if memory is not None:
                pool = torch.cat([memory[0][active], candidates], 1)
                pool_returns = torch.cat([memory[1][active], returns], 1)
            top = pool_returns.topk(k, dim=1).indices  # [planned, k]
            elite = pool.gather(1, top.view(planned, k, 1, 1).expand(-1, -1, steps, n))
            if config.elite_memory:
                kept = pool_returns.gather(1, top)
                if iteration == 0:  # every episode is planned: the first elites are the memory
                    memory = elite, kept
                else:
                    memory[0][active], memory[1][active] = elite, kept
            fitted = torch.nn.functional.one_hot(elite, n_actions).float().mean(1)
            probs[active] = config.smoothing * probs[active] + (1 - config.smoothing) * fitted
            leader = pool_returns.argmax(1)  # [planned]
            lead = pool_returns.gather(1, leader[:, None]).squeeze(1)
            improved = lead > best_return[active]
            winner = pool[torch.arange(planned, device=device), leader]
            best[active] = torch.where(improved.view(-1, 1, 1), winner, best[active])
            best_return[active] = torch.maximum(best_return[active], lead)
            stale[active] = torch.where(improved, 0, stale[active] + 1)
        curve.append(best_return.clone())
        if progress is not None:
            progress(iteration + 1, best_return)
    if config.simplify_rounds:
        best, best_return, tried = simplify(
            env_kwargs, landmarks, best, best_return, start, config, device=device
        )
        candidates_total += tried
    return PlanResult(
        actions=best,
        returns=best_return,
        init_returns=init_return,
        curve=torch.stack(curve),
        candidates=candidates_total,
        config=asdict(config),
        seconds=time.perf_counter() - started,
    )


def check_init_actions(
    config: PlannerConfig, init_actions, shape: tuple, device, n_actions: int = N_ACTIONS
):
    """``init_actions`` as int64 on ``device`` when ``config.init="policy"`` (refused when
    missing, of another shape or out of the action range), else refused when given."""
    if config.init != "policy":
        if init_actions is not None:
            raise ValueError(
                f"init_actions are the start of planner.init=policy, not {config.init!r}"
            )
        return None
    if init_actions is None:
        raise ValueError(
            "planner.init=policy plans from given sequences: pass init_actions [E, T, n]"
        )
    init_actions = torch.as_tensor(init_actions, device=device).long()
    if tuple(init_actions.shape) != shape:
        raise ValueError(
            f"init_actions must have shape [episodes, max_steps, n_uavs] = {list(shape)}, "
            f"got {list(init_actions.shape)}"
        )
    if init_actions.numel() and not bool(((init_actions >= 0) & (init_actions < n_actions)).all()):
        raise ValueError(f"init_actions must be action indices in [0, {n_actions - 1}]")
    return init_actions


def simplify(
    env_kwargs: dict,
    landmarks: torch.Tensor,
    plan: torch.Tensor,
    returns: torch.Tensor,
    start: torch.Tensor,
    config: PlannerConfig,
    *,
    device="cpu",
) -> tuple[torch.Tensor, torch.Tensor, int]:
    """Put ``start``'s actions back into ``plan`` (both ``[E, T, n]``, returns ``[E]``) window
    by window wherever that returns no less (the module's docstring); returns the simplified
    plans, their returns (never below ``returns``) and the sequences rolled out."""
    episodes, steps, n = plan.shape
    window = config.simplify_window
    windows = -(-steps // window)
    # masks [C, T, n]: candidate c = (window w, UAV j) covers steps of w for UAV j
    in_window = (torch.arange(steps, device=device) // window)[None, :] == torch.arange(
        windows, device=device
    )[:, None]  # [W, T]
    masks = (
        in_window[:, None, :, None]
        & torch.eye(n, dtype=torch.bool, device=device)[None, :, None, :]
    )
    masks = masks.reshape(windows * n, steps, n)
    chunks = masks.shape[0]
    env = _env(env_kwargs, episodes * chunks, device)
    layouts = landmarks.repeat_interleave(chunks, 0)
    tried = 0
    for _ in range(config.simplify_rounds):
        departs = plan != start  # [E, T, n]
        touched = (masks[None] & departs[:, None]).flatten(2).any(-1)  # [E, C]
        if not bool(touched.any()):
            break
        reverted = torch.where(masks[None] & departs[:, None], start[:, None], plan[:, None])
        got = _rollout_returns(env, layouts, reverted.reshape(-1, steps, n)).view(episodes, chunks)
        tried += episodes * chunks
        keep = touched & (got >= returns[:, None])  # [E, C]
        together = (keep[:, :, None, None] & masks[None]).any(1) & departs  # [E, T, n]
        joint = torch.where(together, start, plan)
        joint_return = sequence_returns(env_kwargs, landmarks, joint, device=device)
        tried += episodes
        single = torch.where(keep, got, -torch.inf).argmax(1)  # [E]
        single_plan = reverted[torch.arange(episodes, device=device), single]
        single_return = got.gather(1, single[:, None]).squeeze(1)
        use_joint = joint_return >= returns
        use_single = ~use_joint & keep.any(1)
        plan = torch.where(
            use_joint.view(-1, 1, 1),
            joint,
            torch.where(use_single.view(-1, 1, 1), single_plan, plan),
        )
        returns = torch.where(
            use_joint, joint_return, torch.where(use_single, single_return, returns)
        )
        if not bool(keep.any()):
            break
    return plan, returns, tried
