"""The Gymnasium environments: API, the documented observation / reward /
termination, the Monte-Carlo draws of reset(seed), and the paper's policy
reproducing ``auv-track run``."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import auv_mujoco  # noqa: F401  (registers the ids)
from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.engine.results import Results
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.envs.policies import PaperPolicy, PDPolicy
from auv_mujoco.envs.tracking import load_env_scenario
from auv_mujoco.studies.montecarlo import draw_runs

IDS = ("auv_mujoco/Tracking-v0", "auv_mujoco/TrackingMuJoCo-v0")


def rollout(env, policy, options=None, seed=None):
    obs, info = env.reset(seed=seed, options=options)
    infos, observations, rewards = [info], [obs], []
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        observations.append(obs)
        infos.append(info)
        rewards.append(reward)
        if terminated or truncated:
            return np.array(observations), infos, np.array(rewards), terminated, truncated


def test_import_registers_both_ids():
    code = "import auv_mujoco, gymnasium; print(sorted(i for i in gymnasium.registry if i.startswith('auv_mujoco/')))"
    out = subprocess.check_output([sys.executable, "-c", code], text=True).strip()
    assert out == str(sorted(IDS))


@pytest.mark.parametrize("env_id", IDS)
def test_check_env(env_id, monkeypatch):
    from gymnasium.utils.env_checker import check_env

    monkeypatch.setenv("MUJOCO_GL", "egl")
    env = gym.make(env_id, overrides={"simulation.duration": 0.2}, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    # the only complaint allowed: the observation is unbounded (positions and velocities are)
    others = [str(w.message) for w in caught if "infinity" not in str(w.message)]
    assert others == []
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8 and frame.std() > 1.0
    env.close()


def test_paper_policy_reproduces_auv_track_run(run_cli, tmp_path):
    """The env driven by the paper's controller gives the CLI's trajectory, bit
    for bit (the torques travel exactly, ``TorqueAction``; a one-ulp torque
    difference grows to centimetres and other trigger counts over 40 s)."""
    duration = 20.0
    proc = run_cli("run", "--set", f"simulation.duration={duration}", "--out", "cli", "--json", timeout=600)
    assert proc.returncode == 0, proc.stderr
    cli = Results.load(tmp_path / "cli")
    env = gym.make("auv_mujoco/Tracking-v0", overrides={"simulation.duration": duration}, randomize=False)
    observations, infos, rewards, terminated, truncated = rollout(env, PaperPolicy(env), seed=0)
    assert truncated and not terminated and len(rewards) == cli.samples - 1
    np.testing.assert_array_equal(np.array([i["eta"] for i in infos]), cli["eta"])
    np.testing.assert_array_equal(np.array([i["nu"] for i in infos]), cli["nu"])
    episode = env.unwrapped.episode_results()
    # every torque applied to the plant; the last row is never applied (the run ends there): the CLI logs the
    # command its controller computes at that sample, the env the action held, and they differ where a trigger
    # fires on the last sample (q at t = 20 s since the default's kappa_u = 0.05 s)
    np.testing.assert_array_equal(episode["applied"][:-1], cli["applied"][:-1])
    np.testing.assert_array_equal(episode["applied"][-1], episode["applied"][-2])
    assert episode.summary()["distance_to_reference"] == cli.summary()["distance_to_reference"]


def test_reset_seed_draws_montecarlo_runs_and_the_paper_policy_reproduces_them():
    """Episode i after reset(seed=S) is run i of `auv-track montecarlo --seed S`."""
    overrides = {"simulation.duration": 2.0}
    env = gym.make("auv_mujoco/Tracking-v0", scenario="paper-random", overrides=overrides)
    scenario = env.unwrapped.scenario
    runs = draw_runs(scenario, 3, None, seed=11)
    policy = PaperPolicy(env)
    for i in range(3):
        observations, infos, rewards, terminated, truncated = rollout(env, policy, seed=11 if i == 0 else None)
        assert infos[0]["episode_index"] == i
        np.testing.assert_array_equal(infos[0]["eta"], runs.eta0[i])
        np.testing.assert_array_equal(infos[0]["nu"], runs.nu0[i])
        assert infos[0]["uncertainty_seed"] == runs.seed[i]
        assert infos[0]["disturbance_phase"] == runs.phase[i]
        if i == 1:  # one member run through the plain loop: `auv-track run` with the run's --set values
            reference = simulate(runs.member_scenario(scenario, i))
            assert reference.completed
            np.testing.assert_array_equal(np.array([x["eta"] for x in infos]), reference["eta"])
    # a second reset(seed=11) starts the same study again
    obs_a, info_a = env.reset(seed=11)
    np.testing.assert_array_equal(info_a["eta"], runs.eta0[0])


def test_observation_matches_the_state_and_the_controller():
    """Position error, attitude and velocities from the raw state; delta and
    the bound from the paper controller's own log (less its widening W), with
    its speed-scheduled lookahead off (the observation leaves it out: it
    reads the controller's own filtered surge command)."""
    overrides = {"simulation.duration": 3.0, "controller.guidance.lookahead_speed_gain": 0.0}
    env = gym.make("auv_mujoco/Tracking-v0", overrides=overrides, randomize=False)
    observations, infos, _, _, _ = rollout(env, PaperPolicy(env), seed=0)
    scenario = env.unwrapped.scenario
    for k in (0, 1, 500, len(infos) - 1):
        obs, info = observations[k], infos[k]
        ref = scenario.reference.sample(k * scenario.simulation.dt).p
        eta = info["eta"]
        np.testing.assert_allclose(obs[11:14], np.subtract(eta[:3], ref), rtol=0, atol=1e-12)
        np.testing.assert_allclose(obs[14:17], [eta[3], math.sin(eta[4]), math.cos(eta[4])], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(obs[6:11], info["nu"])
    run = simulate(scenario)
    np.testing.assert_allclose(observations[:, 0:3], run["delta"], rtol=0, atol=1e-12)
    # the controller's bound is the observation's plus its self-adjusting widening W
    assert run["widening"].max() > 0  # the surge saturates at the start: W is exercised
    np.testing.assert_allclose(observations[:, 3:6] + run["widening"], run["bound"], rtol=1e-12, atol=0)


def test_reward_is_the_documented_sum():
    weights = {"distance": 0.7, "error": [0.1, 0.2, 0.3], "effort": 0.05, "transmission": 0.01}
    env = gym.make("auv_mujoco/Tracking-v0", overrides={"simulation.duration": 0.05}, reward=weights)
    obs, info = env.reset(seed=4)
    dt = env.unwrapped.dt
    rng = np.random.default_rng(0)
    previous = None
    for k in range(30):
        action = rng.uniform(-1.5, 1.5, 3) if k % 3 else (previous if previous is not None else np.zeros(3))
        clipped = np.clip(action, -1, 1)
        obs, reward, terminated, truncated, info = env.step(action)
        n_tx = 3 if previous is None else int(np.sum(clipped != np.clip(previous, -1, 1)))
        previous = action
        assert info["transmissions"] == n_tx
        distance = np.linalg.norm(obs[11:14])
        expected = (
            -dt * (0.7 * distance + np.dot([0.1, 0.2, 0.3], np.abs(obs[0:3])) + 0.05 * clipped @ clipped) - 0.01 * n_tx
        )
        assert reward == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_truncation_at_the_duration_and_termination_on_pitch_runaway():
    env = gym.make("auv_mujoco/Tracking-v0", overrides={"simulation.duration": 0.01})
    obs, info = env.reset(seed=0)
    flags = [env.step(np.zeros(3))[2:4] for _ in range(10)]
    assert flags == [(False, False)] * 9 + [(False, True)]
    with pytest.raises(gym.error.ResetNeeded):
        env.unwrapped.step(np.zeros(3))
    # full nose-down torque with no restoring moment: theta reaches -pi/2 (Assumption 4)
    env = gym.make(
        "auv_mujoco/Tracking-v0",
        overrides={"simulation.duration": 20.0, "vehicle.restoring": 0.0, "disturbance.scale": 0.0},
        reward={"failure": 5.0},
    )
    obs, info = env.reset(seed=0, options={"nominal": True})
    for k in range(20000):
        obs, reward, terminated, truncated, info = env.step(np.array([0.0, -1.0, 0.0]))
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert info["failure"]["channel"] == "plant" and "pitch" in info["failure"]["reason"]
    assert np.all(np.isfinite(obs)) and reward < -5.0
    assert abs(info["eta"][3]) < math.pi / 2  # the last state before the failure


def test_terminate_outside_bound():
    env = gym.make(
        "auv_mujoco/Tracking-v0", overrides={"simulation.duration": 10.0}, reward={"terminate_outside_bound": True}
    )
    obs, info = env.reset(seed=0, options={"nominal": True})
    for _ in range(10000):  # no thrust at all: the range error outgrows its bound
        obs, reward, terminated, truncated, info = env.step(np.zeros(3))
        if terminated or truncated:
            break
    assert terminated and info["failure"]["reason"].startswith("the error reached the bound")
    i = "uqr".index(info["failure"]["channel"])
    assert abs(obs[i]) >= obs[3 + i]  # the observation that left the bound
    assert info["step"] * env.unwrapped.dt == pytest.approx(info["failure"]["time"])


def test_pd_policy_tracks():
    env = gym.make("auv_mujoco/Tracking-v0", overrides={"simulation.duration": 20.0}, randomize=False)
    observations, infos, rewards, terminated, truncated = rollout(env, PDPolicy(env), seed=0)
    distance = np.linalg.norm(observations[:, 11:14], axis=1)
    assert truncated and not terminated
    assert distance[-5000:].max() < 0.5 * distance[0]  # closer than half the start, over the last 5 s


@pytest.mark.parametrize(
    "kwargs, named",
    [
        ({"overrides": {"controller.Tc": -1.0}}, "controller.Tc"),
        ({"reward": {"distanse": 1.0}}, "distance"),
        ({"draw": {"pitch": 2.0}}, "draw.pitch"),
        ({"render_mode": "ascii"}, "render_mode"),
    ],
)
def test_bad_arguments_name_the_field(kwargs, named):
    with pytest.raises(ScenarioError, match=named):
        gym.make("auv_mujoco/Tracking-v0", **kwargs)


def test_human_mode_needs_a_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ScenarioError, match="display"):
        gym.make("auv_mujoco/TrackingMuJoCo-v0", render_mode="human")


def test_mujoco_env_follows_the_mujoco_plant():
    """TrackingMuJoCo-v0 under the paper policy is `auv-track run --plant mujoco`."""
    overrides = {"simulation.duration": 1.0}
    env = gym.make("auv_mujoco/TrackingMuJoCo-v0", overrides=overrides, randomize=False)
    _, infos, _, terminated, truncated = rollout(env, PaperPolicy(env), seed=0)
    reference = simulate(load_env_scenario(None, overrides, plant="mujoco"))
    assert truncated and reference.plant == "MujocoPlant"
    np.testing.assert_array_equal(np.array([i["eta"] for i in infos]), reference["eta"])


def test_record_episode_statistics_single_and_vector():
    # issue 30: the env's own info["episode"] took the key that Gymnasium's RecordEpisodeStatistics writes, and
    # the wrapper failed (single and vector). The wrapper's statistics are checked against the rewards summed here.
    import gymnasium
    from gymnasium.wrappers import RecordEpisodeStatistics
    from gymnasium.wrappers.vector import RecordEpisodeStatistics as VectorRecordEpisodeStatistics

    env = RecordEpisodeStatistics(gymnasium.make("auv_mujoco/Tracking-v0", max_episode_steps=50))
    obs, info = env.reset(seed=3)
    total, steps, done = 0.0, 0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(np.zeros(3, dtype=env.action_space.dtype))
        total, steps, done = total + float(reward), steps + 1, terminated or truncated
    assert info["episode"]["l"] == steps == 50
    assert info["episode"]["r"] == pytest.approx(total, rel=1e-6)
    assert info["episode_index"] == 0
    env.close()

    venv = VectorRecordEpisodeStatistics(
        gymnasium.make_vec("auv_mujoco/Tracking-v0", num_envs=2, vectorization_mode="vector_entry_point")
    )
    venv.reset(seed=3)
    for _ in range(5):
        _, _, _, _, info = venv.step(np.zeros((2, 3), dtype=venv.action_space.dtype))
    assert list(info["episode_index"]) == [0, 1]
    venv.close()
