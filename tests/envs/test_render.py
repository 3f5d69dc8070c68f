"""Renders in the gymnasium way: ``render_mode="rgb_array"`` frames of the current state for
both front doors, videos through ``gymnasium.wrappers.RecordVideo``, and a flat observation
that stable-baselines3's checker accepts."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import RecordVideo
from pettingzoo.test import render_test
from pettingzoo.utils.conversions import parallel_to_aec

import uav_marl.envs  # noqa: F401  (registers the id)
from uav_marl.envs.gymnasium import ENV_ID
from uav_marl.envs.pettingzoo import parallel_env

SMALL = {"n_uavs": 3, "accel": 5.0, "max_steps": 20}


def test_gymnasiums_checker_passes_with_rgb_array_frames():
    env = gymnasium.make(ENV_ID, render_mode="rgb_array", **SMALL)
    assert env.metadata["render_modes"] == ["rgb_array", "human"]
    assert env.metadata["render_fps"] == 10
    check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (400, 400, 3)


def test_a_frame_is_the_current_state():
    """Frames follow the state: the same state draws the same frame, a moved swarm another."""
    env = gymnasium.make(ENV_ID, render_mode="rgb_array", **SMALL)
    env.reset(seed=1)
    first = env.render()
    assert np.array_equal(first, env.render())
    for _ in range(5):
        env.step(np.full(3, 1))  # every UAV thrusts +x
    moved = (env.render() != first).any(-1).mean()  # the share of pixels that changed
    assert moved > 0.005, moved
    env.reset(seed=1)
    assert np.array_equal(env.render(), first)


def test_record_video_films_one_frame_per_step(tmp_path):
    from moviepy import VideoFileClip

    env = RecordVideo(
        gymnasium.make(ENV_ID, render_mode="rgb_array", **SMALL),
        str(tmp_path),
        episode_trigger=lambda episode: True,
        disable_logger=True,
    )
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.full(3, 3))
        done = terminated or truncated
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    frames = list(VideoFileClip(str(video)).iter_frames())
    assert len(frames) == SMALL["max_steps"] + 1  # the reset, then one per step
    assert np.abs(frames[-1].astype(int) - frames[0]).mean() > 0.5  # the UAVs moved


def test_pettingzoos_render_test_passes():
    render_test(
        lambda render_mode=None: parallel_to_aec(parallel_env(render_mode=render_mode, **SMALL))
    )
    env = parallel_env(render_mode="rgb_array", **SMALL)
    env.reset(seed=0)
    assert env.render().shape == (400, 400, 3)


def test_no_render_mode_renders_nothing_and_a_bad_one_is_named():
    env = gymnasium.make(ENV_ID, **SMALL)
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert env.render() is None
    assert parallel_env(**SMALL).render() is None
    for make in (
        lambda: gymnasium.make(ENV_ID, render_mode="ansi"),
        lambda: parallel_env(render_mode="ansi"),
    ):
        with pytest.raises(
            ValueError, match=r"render_mode must be one of \['rgb_array', 'human'\]"
        ):
            make()


def test_the_flat_observation_passes_stable_baselines3s_checker_silently(recwarn):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gymnasium.make(ENV_ID, flat_observation=True, **SMALL)
    obs, _ = env.reset(seed=0)
    joint, _ = gymnasium.make(ENV_ID, **SMALL).reset(seed=0)
    assert obs.shape == (3 * joint.shape[1],) and np.array_equal(obs, joint.reshape(-1))
    sb3_check_env(env.unwrapped)
    assert not [w for w in recwarn if "stable_baselines3" in w.filename], [
        str(w.message) for w in recwarn
    ]
