"""The cross-entropy planner over open-loop action sequences (uav_marl.planning.cem)."""

import itertools

import pytest
import torch

from tests.helpers import compose_config
from uav_marl.builders import env_keywords
from uav_marl.planning import PlannerConfig, plan_episodes, sequence_returns
from uav_marl.planning.cem import relay_sequences


def quick_kwargs(**changes) -> dict:
    kwargs = env_keywords(compose_config("experiment=quick").env)
    kwargs.update({"max_steps": 40, **changes})
    return kwargs


def layouts(episodes: int, m: int, limit: float, seed: int = 3) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    return (torch.rand(episodes, m, 2, generator=gen) * 2 - 1) * limit


SMALL = PlannerConfig(population=48, elites=6, iterations=6)


def test_started_from_the_relay_it_never_returns_less_on_any_episode():
    kwargs = quick_kwargs()
    landmarks = layouts(6, 1, 6.0)
    result = plan_episodes(kwargs, landmarks, SMALL)
    _, relay = relay_sequences(kwargs, landmarks, 40)
    assert torch.equal(result.init_returns, relay)
    assert (result.returns >= relay).all()
    assert (result.returns > relay).any()  # and it finds better plans than the relay's
    assert result.curve.shape == (7, 6) and (result.curve.diff(dim=0) >= 0).all()
    assert result.candidates == 6 * 6 * 48


@pytest.mark.slow
def test_from_a_uniform_start_it_beats_hovering_on_quick():
    kwargs = quick_kwargs()
    landmarks = layouts(4, 1, 6.0)
    config = PlannerConfig(population=128, elites=12, iterations=30, init="uniform")
    result = plan_episodes(kwargs, landmarks, config)
    hover = sequence_returns(kwargs, landmarks, torch.zeros(4, 40, 3, dtype=torch.long))
    assert result.init_returns.isnan().all()
    assert (result.returns > hover).all(), (result.returns, hover)


def test_the_same_seed_gives_the_same_sequences():
    kwargs, landmarks = quick_kwargs(), layouts(3, 1, 6.0)
    first = plan_episodes(kwargs, landmarks, SMALL)
    again = plan_episodes(kwargs, landmarks, SMALL)
    other = plan_episodes(kwargs, landmarks, PlannerConfig(**{**SMALL.__dict__, "seed": 1}))
    assert torch.equal(first.actions, again.actions) and torch.equal(first.curve, again.curve)
    assert not torch.equal(first.actions, other.actions)


def test_replaying_the_best_sequence_in_a_fresh_env_reproduces_its_return_exactly():
    kwargs = quick_kwargs(n_uavs=4, n_landmarks=2)
    landmarks = layouts(5, 2, 6.0)
    result = plan_episodes(kwargs, landmarks, SMALL)
    replayed = sequence_returns(kwargs, landmarks, result.actions)
    assert torch.equal(replayed, result.returns)


@pytest.mark.slow
def test_on_one_uav_it_is_within_one_percent_of_a_brute_force_over_out_and_back_plans():
    """One UAV, one landmark within the link range: every plan 'fly along one axis for k
    steps, then back for j steps, then hover' is tried; the planner does at least as well
    as the best of them, to 1%."""
    steps = 30
    kwargs = quick_kwargs(n_uavs=1, n_landmarks=1, max_steps=steps, l_wave=4.0)
    landmark = torch.tensor([[[2.5, 0.0]]])
    back = {1: 2, 2: 1, 3: 4, 4: 3}  # MPE order: 1 +x, 2 -x, 3 +y, 4 -y
    plans = []
    for direction, out, home in itertools.product((1, 2, 3, 4), range(steps + 1), range(steps)):
        if out + home <= steps:
            seq = [direction] * out + [back[direction]] * home + [0] * (steps - out - home)
            plans.append(seq)
    family = torch.tensor(plans).unsqueeze(-1)  # [P, T, 1]
    brute = sequence_returns(kwargs, landmark.expand(len(plans), 1, 2), family).max()
    result = plan_episodes(kwargs, landmark, PlannerConfig(population=128, iterations=40))
    assert result.returns.item() >= brute.item() - 0.01 * abs(brute.item())


@pytest.mark.parametrize(
    "changes,name",
    [
        ({"population": 1}, "planner.population"),
        ({"elites": 0}, "planner.elites"),
        ({"elites": 300}, "planner.elites"),
        ({"smoothing": 1.0}, "planner.smoothing"),
        ({"init": "mappo"}, "planner.init"),
        ({"init_confidence": 1.5}, "planner.init_confidence"),
        ({"iterations": 0, "init": "uniform"}, "planner.iterations"),
        ({"patience": -1}, "planner.patience"),
    ],
)
def test_bad_keys_are_refused_by_name(changes, name):
    with pytest.raises(ValueError, match=name.replace(".", r"\.")):
        plan_episodes(quick_kwargs(), layouts(1, 1, 6.0), PlannerConfig(**changes))


def test_a_plan_is_cached_by_its_keys_and_layouts(tmp_path):
    """The same env keys, planner keys and layouts give the cached plan without planning
    (its progress is never called); a changed planner key or layout plans anew."""
    from uav_marl.planning.plan_cache import cached_plan

    env_kwargs, landmarks = quick_kwargs(), layouts(3, 1, 4.0)
    config = PlannerConfig(population=16, elites=4, iterations=2)
    calls = []
    first, cached = cached_plan(env_kwargs, landmarks, config, cache=tmp_path,
                                progress=lambda i, best: calls.append(i))  # fmt: skip
    assert not cached and calls == [1, 2]
    again, cached = cached_plan(env_kwargs, landmarks, config, cache=tmp_path,
                                progress=lambda i, best: calls.append(i))  # fmt: skip
    assert cached and calls == [1, 2]
    assert torch.equal(again.actions, first.actions) and again.actions.dtype == torch.long
    assert torch.equal(again.returns, first.returns) and torch.equal(again.curve, first.curve)
    _, cached = cached_plan(env_kwargs, landmarks, PlannerConfig(population=16, elites=4,
                            iterations=2, seed=1), cache=tmp_path)  # fmt: skip
    assert not cached
    _, cached = cached_plan(env_kwargs, landmarks + 0.5, config, cache=tmp_path)
    assert not cached


@pytest.mark.parametrize("init", ["relay", "uniform"])
def test_elite_memory_keeps_the_guarantees_and_rolls_out_no_remembered_plan(init):
    """planner.elite_memory: never below the relay, monotone, deterministic, every candidate a
    fresh draw (population per episode and iteration, none rolled out twice), and the best
    plan's return is still its replayed return."""
    kwargs = quick_kwargs(n_uavs=3, n_landmarks=2)
    landmarks = layouts(4, 2, 6.0)
    config = PlannerConfig(population=48, elites=6, iterations=8, elite_memory=True, init=init)
    result = plan_episodes(kwargs, landmarks, config)
    again = plan_episodes(kwargs, landmarks, config)
    assert torch.equal(result.actions, again.actions)
    assert result.candidates == 4 * 8 * 48
    assert (result.curve[1:].diff(dim=0) >= 0).all()
    if init == "relay":
        assert (result.returns >= result.init_returns).all()
    assert torch.equal(sequence_returns(kwargs, landmarks, result.actions), result.returns)


def test_patience_stops_planning_the_episodes_that_stalled():
    """planner.patience=k: an episode whose best has not improved for k iterations is no
    longer rolled out (fewer candidates; its curve flat from then on), and the episodes still
    improving get the same draws as long as every episode is planned."""
    kwargs, landmarks = quick_kwargs(), layouts(6, 1, 6.0)
    full = plan_episodes(kwargs, landmarks, PlannerConfig(population=32, elites=4, iterations=25))
    patient = PlannerConfig(population=32, elites=4, iterations=25, patience=3)
    result = plan_episodes(kwargs, landmarks, patient)
    assert result.candidates < 6 * 25 * 32
    assert result.candidates % 32 == 0
    curve = result.curve
    for e in range(6):
        gains = (curve[1:, e] > curve[:-1, e]).nonzero()
        last = int(gains[-1]) + 1 if len(gains) else 0  # the iteration of its last gain
        assert (curve[last:, e] == curve[-1, e]).all()
    first_stop = next(
        i for i in range(1, 26) if (curve[max(0, i - 3) : i + 1].diff(dim=0) == 0).all(0).any()
    )
    assert torch.equal(result.curve[:first_stop], full.curve[:first_stop])
    assert (result.returns >= result.init_returns).all()


def test_new_planner_keys_at_their_neutral_values_keep_the_cache_keys():
    """The keys added after the caches' first version (elite_memory, patience) are left out of
    the hashed spec at their neutral values, so earlier plans stay valid; set, they change it."""
    from uav_marl.planning.plan_cache import plan_key

    kwargs, landmarks = quick_kwargs(), layouts(2, 1, 6.0)
    base = PlannerConfig()
    assert "elite_memory" not in base.key_fields() and "patience" not in base.key_fields()
    assert set(base.key_fields()) == {
        "population", "elites", "iterations", "smoothing", "init", "init_confidence", "seed"
    }  # fmt: skip
    keys = {
        plan_key(kwargs, landmarks, PlannerConfig(**changes), "cpu")
        for changes in ({}, {"elite_memory": True}, {"patience": 5})
    }
    assert len(keys) == 3


def test_the_mission_terms_switched_off_keep_the_cache_keys_of_earlier_plans():
    """Env keys added after the caches' first version (the mission terms) are left out of the
    hashed spec at their neutral values: a config of before them hashes as one of now."""
    from uav_marl.planning.plan_cache import plan_key
    from uav_marl.planning.yardstick import cache_key

    now, landmarks = quick_kwargs(), layouts(2, 1, 6.0)
    before = {k: v for k, v in now.items() if k not in ("w_visit", "w_delivery", "delivery_rate")}
    assert set(now) - set(before) == {"w_visit", "w_delivery", "delivery_rate"}
    config = PlannerConfig()
    assert plan_key(now, landmarks, config, "cpu") == plan_key(before, landmarks, config, "cpu")
    assert cache_key(now, config, 8, 1) == cache_key(before, config, 8, 1)
    keys = {plan_key({**now, k: 1.0}, landmarks, config, "cpu") for k in set(now) - set(before)}
    assert len(keys) == 3 and plan_key(now, landmarks, config, "cpu") not in keys


def test_the_air_relays_revision_is_in_the_air_keys_only(monkeypatch):
    """The relay starts the planner and scores the yardstick, so the air relay's revision
    (issue 51's shared hub) is part of every key in the air: a plan or a yardstick made with
    an earlier air relay is not reused. The plane's keys do not carry it."""
    from uav_marl.planning import plan_cache
    from uav_marl.planning.plan_cache import plan_key
    from uav_marl.planning.yardstick import cache_key

    plane, landmarks = quick_kwargs(), layouts(2, 1, 6.0)
    air = {**plane, "dims": 3, "link": {"name": "a2g"}}
    config = PlannerConfig()

    def keys():
        return [plan_key(kw, landmarks, config, "cpu") for kw in (plane, air)] + [
            cache_key(kw, config, 8, 1) for kw in (plane, air)
        ]

    before = keys()
    monkeypatch.setattr(plan_cache, "AIR_RELAY_REVISION", plan_cache.AIR_RELAY_REVISION + 1)
    after = keys()
    assert before[0] == after[0] and before[2] == after[2]  # the plane's keys
    assert before[1] != after[1] and before[3] != after[3]  # the air's


def test_elite_memory_with_one_elite_keeps_planning_the_episodes_that_improve():
    """elites=1 with elite_memory and a relay start: the memory is the first elite set, not a
    view of the best plan (writing it there made every improvement look like none, so
    patience stopped improving episodes)."""
    kwargs, landmarks = quick_kwargs(), layouts(6, 1, 6.0)
    config = PlannerConfig(population=32, elites=1, iterations=3, elite_memory=True, patience=1)
    result = plan_episodes(kwargs, landmarks, config)
    improved_first = result.curve[1] > result.curve[0]
    assert improved_first.any()
    assert result.candidates >= 6 * 32 + int(improved_first.sum()) * 32
    assert (result.returns >= result.init_returns).all()


def random_sequences(episodes: int, steps: int, n: int, seed: int = 11) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    return torch.randint(0, 5, (episodes, steps, n), generator=gen)


@pytest.mark.parametrize("simplify_rounds", [0, 2])
def test_started_from_a_policys_sequences_it_never_returns_less_on_any_episode(simplify_rounds):
    """planner.init=policy: the given sequences are the first best (expert iteration seeds the
    planner with the student's own episodes), so no plan returns less than them; with the
    simplification either (a revert is kept only when it costs nothing)."""
    kwargs = quick_kwargs()
    landmarks = layouts(6, 1, 6.0)
    start = random_sequences(6, 40, 3)
    own = sequence_returns(kwargs, landmarks, start)
    config = PlannerConfig(
        population=32, elites=4, iterations=4, init="policy", simplify_rounds=simplify_rounds
    )
    result = plan_episodes(kwargs, landmarks, config, init_actions=start)
    assert torch.equal(result.init_returns, own)
    assert bool((result.returns >= own).all()), result.returns - own
    assert bool((result.returns > own).any())  # random flight is easy to improve on
    replayed = sequence_returns(kwargs, landmarks, result.actions)
    assert torch.allclose(replayed, result.returns)  # the returns are the plans' own


def test_the_simplification_puts_the_start_back_where_it_costs_no_return():
    """A plan of 8 iterations from the relay departs from the relay's actions at many steps
    that buy nothing; simplified, it departs at fewer of them and returns no less."""
    kwargs = quick_kwargs()
    landmarks = layouts(6, 1, 6.0)
    relay, _ = relay_sequences(kwargs, landmarks, 40)
    plain = plan_episodes(kwargs, landmarks, PlannerConfig(population=32, elites=4, iterations=8))
    tidy = plan_episodes(
        kwargs, landmarks,
        PlannerConfig(population=32, elites=4, iterations=8, simplify_rounds=3, simplify_window=5),
    )  # fmt: skip
    assert bool((tidy.returns >= plain.returns).all())
    departs_plain = (plain.actions != relay).float().mean()
    departs_tidy = (tidy.actions != relay).float().mean()
    assert departs_tidy < 0.7 * departs_plain, (departs_plain, departs_tidy)
    assert torch.allclose(sequence_returns(kwargs, landmarks, tidy.actions), tidy.returns)


@pytest.mark.parametrize(
    "changes, given, message",
    [
        ({"init": "policy"}, None, "planner.init=policy plans from given sequences"),
        ({"init": "relay"}, "ok", "init_actions are the start of planner.init=policy"),
        ({"init": "policy"}, "short", r"init_actions must have shape \[episodes, max_steps"),
        ({"init": "policy"}, "big", r"action indices in \[0, 4\]"),
        ({"init": "uniform", "simplify_rounds": 1}, None, "planner.simplify_rounds puts"),
        ({"simplify_window": 0}, None, "planner.simplify_window must be"),
    ],
)
def test_bad_starting_sequences_are_refused_by_name(changes, given, message):
    kwargs, landmarks = quick_kwargs(), layouts(2, 1, 6.0)
    sequences = {
        None: None,
        "ok": random_sequences(2, 40, 3),
        "short": random_sequences(2, 39, 3),
        "big": random_sequences(2, 40, 3) + 5,
    }[given]
    with pytest.raises(ValueError, match=message):
        plan_episodes(
            kwargs, landmarks, PlannerConfig(iterations=1, **changes), init_actions=sequences
        )


def test_a_truncated_cache_file_is_planned_again_with_a_warning(tmp_path, caplog):
    from uav_marl.planning.plan_cache import cached_plan

    env_kwargs, landmarks = quick_kwargs(), layouts(3, 1, 4.0)
    config = PlannerConfig(population=16, elites=4, iterations=2)
    first, _ = cached_plan(env_kwargs, landmarks, config, cache=tmp_path)
    (file,) = tmp_path.glob("*.pt")
    file.write_bytes(file.read_bytes()[:100])  # a write cut short
    with caplog.at_level("WARNING", logger="uav_marl.planning"):
        again, cached = cached_plan(env_kwargs, landmarks, config, cache=tmp_path)
    assert not cached and torch.equal(again.actions, first.actions)
    assert f"{file} is unreadable" in caplog.text and "planning it again" in caplog.text
    assert cached_plan(env_kwargs, landmarks, config, cache=tmp_path)[1]  # whole again


def test_planning_leaves_the_global_generator_as_a_cache_hit_does(tmp_path):
    """A taught run's plans are made on its first run and read on a resume or a repeat: both
    must leave torch's generator where it was, or the two runs sample different rollouts."""
    from uav_marl.planning.plan_cache import cached_plan

    env_kwargs, landmarks = quick_kwargs(), layouts(2, 1, 4.0)
    config = PlannerConfig(population=16, elites=4, iterations=2)
    for expect_cached in (False, True):
        torch.manual_seed(3)
        _, cached = cached_plan(env_kwargs, landmarks, config, cache=tmp_path)
        drawn = torch.rand(4)
        torch.manual_seed(3)
        assert cached == expect_cached and torch.equal(drawn, torch.rand(4))


def test_concurrent_writers_of_one_key_leave_a_readable_file(tmp_path, monkeypatch):
    """Two jobs planning the same key at once (a joblib sweep over seeds): both writes
    overlap (each saves slowly, in two halves, while the other writes), yet both finish and
    the file left is whole; no temporary file is left behind."""
    import threading

    from uav_marl.planning import plan_cache

    real_save, barrier = torch.save, threading.Barrier(2)

    def slow_save(obj, path):
        import io

        buffer = io.BytesIO()
        real_save(obj, buffer)
        data = buffer.getvalue()
        with open(path, "wb") as f:
            f.write(data[: len(data) // 2])
            f.flush()
            barrier.wait(timeout=30)  # both writers are half-way through
            f.write(data[len(data) // 2 :])

    monkeypatch.setattr(plan_cache.torch, "save", slow_save)
    env_kwargs, landmarks = quick_kwargs(), layouts(3, 1, 4.0)
    config = PlannerConfig(population=16, elites=4, iterations=2)
    errors, results = [], []

    def job():
        try:
            results.append(plan_cache.cached_plan(env_kwargs, landmarks, config, cache=tmp_path))
        except Exception as err:  # noqa: BLE001 - the test reports any failure
            errors.append(err)

    threads = [threading.Thread(target=job) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert not errors, errors
    monkeypatch.setattr(plan_cache.torch, "save", real_save)
    assert [p.name for p in tmp_path.iterdir()] == [
        f"{plan_cache.plan_key(env_kwargs, landmarks, config, 'cpu')}.pt"
    ]
    read, cached = plan_cache.cached_plan(env_kwargs, landmarks, config, cache=tmp_path)
    assert cached and torch.equal(read.actions, results[0][0].actions)


def test_the_plan_cache_counts_the_seconds_a_cached_plan_took():
    from uav_marl.planning.plan_cache import cached_plan

    env_kwargs, landmarks = quick_kwargs(), layouts(2, 1, 4.0)
    config = PlannerConfig(population=16, elites=4, iterations=2)
    made, _ = cached_plan(env_kwargs, landmarks, config)
    read, cached = cached_plan(env_kwargs, landmarks, config)
    assert cached and made.seconds > 0 and read.seconds == made.seconds


def test_a_policys_sequences_are_part_of_the_plan_key():
    from uav_marl.planning.plan_cache import plan_key

    kwargs, landmarks = quick_kwargs(), layouts(2, 1, 4.0)
    config = PlannerConfig(init="policy")
    one, two = random_sequences(2, 40, 3, seed=1), random_sequences(2, 40, 3, seed=2)
    keys = {plan_key(kwargs, landmarks, config, "cpu", s) for s in (one, two)}
    assert len(keys) == 2
    relay = PlannerConfig()
    assert plan_key(kwargs, landmarks, relay, "cpu") == plan_key(
        kwargs, landmarks, relay, "cpu", None
    )


def test_in_the_air_it_plans_seven_actions_from_the_relay_and_replays_exactly():
    kwargs = env_keywords(compose_config("experiment=quick3d").env)
    kwargs["max_steps"] = 40
    landmarks = layouts(4, 1, 6.0)
    result = plan_episodes(kwargs, landmarks, SMALL)
    _, relay = relay_sequences(kwargs, landmarks, 40)
    assert torch.equal(result.init_returns, relay) and (result.returns >= relay).all()
    assert int(result.actions.max()) <= 6 and bool((result.actions >= 5).any())  # up or down
    assert torch.equal(sequence_returns(kwargs, landmarks, result.actions), result.returns)


def test_the_plane_hashes_as_before_the_air_existed():
    """``dims``, ``z_min`` and ``z_max`` at their neutral values (the plane) are left out of
    the plan cache's keys: plans made before 3-D flight stay valid; the air is another key."""
    from uav_marl.planning.plan_cache import plan_key

    now, landmarks = quick_kwargs(), layouts(2, 1, 6.0)
    before = {k: v for k, v in now.items() if k not in ("dims", "z_min", "z_max")}
    assert set(now) - set(before) == {"dims", "z_min", "z_max"}
    config = PlannerConfig()
    assert plan_key(now, landmarks, config, "cpu") == plan_key(before, landmarks, config, "cpu")
    assert plan_key({**now, "dims": 3}, landmarks, config, "cpu") != plan_key(
        now, landmarks, config, "cpu"
    )
