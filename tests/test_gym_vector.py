"""The vector environment: N sub-environments that are the single environment
(bit for bit: the same compiled blocks and the reward summed in one order), Monte-Carlo starts,
next-step autoreset, and per-run failures."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import auv_mujoco  # noqa: F401
from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.envs.vector import TrackingVectorEnv


def make_vec(n, **kwargs):
    return gym.make_vec("auv_mujoco/Tracking-v0", num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def test_make_vec_gives_the_batch_env():
    env = make_vec(5, overrides={"simulation.duration": 0.1})
    assert isinstance(env.unwrapped, TrackingVectorEnv)
    assert env.observation_space.shape == (5, 17) and env.action_space.shape == (5, 3)
    obs, info = env.reset(seed=0)
    assert obs.shape == (5, 17) and env.observation_space.contains(obs)


@pytest.mark.parametrize("scenario", ["paper", "paper-random"])
def test_sub_environments_are_single_environments(scenario):
    """Sub-env j of a vector reset with seed S = episode j of a single env reset with seed S,
    step for step under the same random actions (paper-random: Delta redrawn every sample)."""
    n, steps, overrides = 3, 300, {"simulation.duration": 0.3}
    vec = make_vec(n, scenario=scenario, overrides=overrides, reward={"error": [0.1, 0.1, 0.1]})
    obs, info = vec.reset(seed=5)
    singles, single_obs = [], []
    for j in range(n):
        env = gym.make(
            "auv_mujoco/Tracking-v0", scenario=scenario, overrides=overrides, reward={"error": [0.1, 0.1, 0.1]}
        )
        o, i = env.reset(seed=5)
        for _ in range(j):
            o, i = env.reset()
        singles.append(env)
        single_obs.append(o)
    np.testing.assert_array_equal(obs, np.array(single_obs))
    rng = np.random.default_rng(1)
    for k in range(steps):
        actions = rng.uniform(-1.2, 1.2, (n, 3))
        obs, reward, terminated, truncated, info = vec.step(actions)
        for j, env in enumerate(singles):
            o, r, te, tr, _ = env.step(actions[j])
            np.testing.assert_array_equal(obs[j], o)
            assert reward[j] == r  # summed in the same order: bit for bit
            assert (terminated[j], truncated[j]) == (te, tr)
    assert truncated.all()


def test_next_step_autoreset_draws_the_next_runs():
    n, overrides = 4, {"simulation.duration": 0.01}
    vec = make_vec(n, overrides=overrides)
    vec.reset(seed=9)
    for _ in range(9):
        obs, reward, terminated, truncated, info = vec.step(np.zeros((n, 3)))
        assert not truncated.any()
    obs, reward, terminated, truncated, info = vec.step(np.zeros((n, 3)))
    assert truncated.all() and list(info["step"]) == [10] * n
    obs, reward, terminated, truncated, info = vec.step(np.ones((n, 3)))  # the action is ignored
    assert not (terminated.any() or truncated.any()) and np.all(reward == 0.0)
    assert list(info["step"]) == [0] * n and list(info["episode_index"]) == list(range(n, 2 * n))
    single = gym.make("auv_mujoco/Tracking-v0", overrides=overrides)
    single.reset(seed=9)
    for j in range(2 * n):
        o, i = single.reset() if j else single.reset(seed=9)
        if j >= n:
            np.testing.assert_array_equal(obs[j - n], o)


def test_one_failure_ends_only_its_episode():
    n = 3
    vec = make_vec(
        n,
        overrides={"simulation.duration": 20.0, "vehicle.restoring": 0.0, "disturbance.scale": 0.0},
        randomize=False,
        reward={"failure": 7.0},
    )
    vec.reset(seed=0)
    actions = np.zeros((n, 3))
    actions[1, 1] = -1.0  # full nose-down torque on run 1 only: its pitch reaches -pi/2
    for k in range(20000):
        obs, reward, terminated, truncated, info = vec.step(actions)
        if terminated.any():
            break
    assert list(terminated) == [False, True, False] and not truncated.any()
    assert info["_failure"][1] and info["failure"][1]["channel"] == "plant"
    assert "pitch" in info["failure"][1]["reason"] and info["failure"][0] is None
    assert reward[1] < -7.0 and np.all(np.isfinite(obs))
    obs, reward, terminated, truncated, info = vec.step(actions)  # run 1 restarts, the others go on
    assert list(info["step"]) == [k + 2, 0, k + 2]


def test_bad_arguments():
    with pytest.raises(ScenarioError, match="num_envs"):
        TrackingVectorEnv(num_envs=0)
    env = make_vec(2, overrides={"simulation.duration": 0.01})
    env.reset(seed=0)
    with pytest.raises(ScenarioError, match="actions"):
        env.step(np.zeros((3, 3)))
