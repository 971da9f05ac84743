"""The environments as Gymnasium's and the RL libraries' clients use them (issue 30): frame_skip and
render_fps, the registration's max_episode_steps, float32 spaces, per-sub-environment seeds, the vector
autoreset modes, and the standard wrappers; SB3 where it is installed."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import auv_mujoco  # noqa: F401  (registers the ids)
from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.envs.tracking import load_env_scenario

IDS = ("auv_mujoco/Tracking-v0", "auv_mujoco/TrackingMuJoCo-v0")
SHORT = {"simulation.duration": 0.05}  # 50 samples of 1 ms


def make_vec(n, **kwargs):
    return gym.make_vec("auv_mujoco/Tracking-v0", num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


@pytest.mark.parametrize("env_id", IDS)
def test_registered_max_episode_steps_is_the_default_episode(env_id):
    n_steps = load_env_scenario(None, None).simulation.n_steps
    assert gym.spec(env_id).max_episode_steps == n_steps
    env = gym.make(env_id)
    assert env.spec.max_episode_steps == n_steps and env.unwrapped.episode_steps == n_steps
    assert gym.make(env_id, frame_skip=8).unwrapped.episode_steps == math.ceil(n_steps / 8)


@pytest.mark.parametrize("frame_skip", [1, 7])
def test_frame_skip_is_the_action_held_over_that_many_periods(frame_skip):
    """A step of frame_skip = F is F steps of the one-period env with the same action: the same
    observation, the rewards' sum (in order: bit for bit), the same sample index; the last step of an
    episode F does not divide is shorter."""
    fine = gym.make("auv_mujoco/Tracking-v0", overrides=SHORT, reward={"error": [0.1, 0.2, 0.3]})
    coarse = gym.make(
        "auv_mujoco/Tracking-v0", overrides=SHORT, reward={"error": [0.1, 0.2, 0.3]}, frame_skip=frame_skip
    )
    assert coarse.unwrapped.metadata["render_fps"] == pytest.approx(1.0 / (0.001 * frame_skip), rel=1e-12)
    o_fine, _ = fine.reset(seed=2)
    o_coarse, _ = coarse.reset(seed=2)
    np.testing.assert_array_equal(o_fine, o_coarse)
    rng = np.random.default_rng(0)
    steps = 0
    while True:
        action = rng.uniform(-1.2, 1.2, 3)
        total, transmissions = 0.0, 0
        for _ in range(frame_skip):
            o_fine, r, te_f, tr_f, i_fine = fine.step(action)
            total, transmissions = total + r, transmissions + i_fine["transmissions"]
            if te_f or tr_f:
                break
        o_coarse, r_coarse, te, tr, i_coarse = coarse.step(action)
        steps += 1
        np.testing.assert_array_equal(o_coarse, o_fine)
        assert r_coarse == total and (te, tr) == (te_f, tr_f)
        assert i_coarse["step"] == i_fine["step"] and i_coarse["transmissions"] == transmissions
        if te or tr:
            break
    assert tr and steps == math.ceil(50 / frame_skip) == coarse.unwrapped.episode_steps
    # the episode's log holds every sampling period, whatever the step
    assert coarse.unwrapped.episode_results().samples == fine.unwrapped.episode_results().samples == 51


def test_float32_spaces():
    from gymnasium.utils.env_checker import check_env

    env64 = gym.make("auv_mujoco/Tracking-v0", overrides=SHORT)
    env32 = gym.make("auv_mujoco/Tracking-v0", overrides=SHORT, dtype="float32")
    assert env32.observation_space.dtype == env32.action_space.dtype == np.float32
    o64, _ = env64.reset(seed=1)
    o32, _ = env32.reset(seed=1)
    assert o32.dtype == np.float32 and env32.observation_space.contains(o32)
    np.testing.assert_array_equal(o32, o64.astype(np.float32))
    action = np.float32([0.3, -0.2, 0.1])
    np.testing.assert_array_equal(env32.step(action)[0], env64.step(action.astype(np.float64))[0].astype(np.float32))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make("auv_mujoco/Tracking-v0", overrides=SHORT, dtype="float32").unwrapped)
    assert [str(w.message) for w in caught if "infinity" not in str(w.message)] == []
    vec = make_vec(2, overrides=SHORT, dtype=np.float32)
    obs, _ = vec.reset(seed=0)
    assert obs.dtype == np.float32 and vec.observation_space.contains(obs)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"frame_skip": 0}, "frame_skip"),
        ({"frame_skip": 2.5}, "frame_skip"),
        ({"frame_skip": 51}, "frame_skip"),
        ({"dtype": "float16"}, "dtype"),
        ({"randomize": "yes"}, "randomize"),
    ],
)
def test_bad_new_arguments_name_the_field(kwargs, field):
    with pytest.raises(ScenarioError, match=field):
        gym.make("auv_mujoco/Tracking-v0", overrides=SHORT, **kwargs)
    with pytest.raises(ScenarioError, match=field):
        make_vec(2, overrides=SHORT, **kwargs)


@pytest.mark.parametrize("frame_skip", [1, 3])
def test_vector_rewards_equal_the_single_envs_bit_for_bit(frame_skip):
    """The docs' claim: every sub-environment is the single env, rewards included (summed in one order),
    through a failure (pitch runaway on sub-env 1: its last finite observation, as the single env)."""
    n = 3
    kwargs = {
        "overrides": {"simulation.duration": 1.0, "vehicle.restoring": 0.0, "disturbance.scale": 0.0},
        "reward": {"error": [0.1, 0.2, 0.3], "transmission": 0.01},
        "frame_skip": frame_skip,
    }
    vec = make_vec(n, **kwargs)
    obs, _ = vec.reset(seed=[4, 5, 6])
    singles = [gym.make("auv_mujoco/Tracking-v0", **kwargs) for _ in range(n)]
    for j, env in enumerate(singles):
        np.testing.assert_array_equal(env.reset(seed=4 + j)[0], obs[j])
    rng = np.random.default_rng(1)
    done = np.zeros(n, bool)
    ended_by_failure = False
    while not done.all():
        actions = rng.uniform(-1.2, 1.2, (n, 3))
        actions[1] = [0.0, -1.0, 0.0]  # full nose-down torque: the pitch runs to -pi/2 (Assumption 4)
        obs, reward, terminated, truncated, info = vec.step(actions)
        for j, env in enumerate(singles):
            if done[j]:
                continue
            o, r, te, tr, i = env.step(actions[j])
            np.testing.assert_array_equal(obs[j], o)
            assert reward[j] == r and (terminated[j], truncated[j]) == (te, tr)
            if te:
                ended_by_failure = True
                assert info["failure"][j] == i["failure"]
            done[j] = te or tr
        if done.any():
            break
    assert ended_by_failure and list(terminated) == [False, True, False]


def test_a_seed_list_gives_each_sub_environment_its_own_study():
    vec = make_vec(3, overrides={"simulation.duration": 0.01}, scenario="paper-random")
    obs, info = vec.reset(seed=[7, 8, 9])
    for _ in range(11):  # 10 steps to truncation, then the next-step autoreset
        obs, *_, info = vec.step(np.zeros((3, 3)))
    for j, seed in enumerate((7, 8, 9)):
        single = gym.make("auv_mujoco/Tracking-v0", overrides={"simulation.duration": 0.01}, scenario="paper-random")
        single.reset(seed=seed)
        second, second_info = single.reset()  # that study's next run
        np.testing.assert_array_equal(obs[j], second)
        assert info["episode_index"][j] == second_info["episode_index"] == 1
    obs_none, _ = vec.reset(seed=[None, 8, None])
    assert obs_none.shape == (3, 17)
    for bad in ([1, 2], [1, 2, -3], [1, 2, 2.5], "seed", 1.5, True):
        with pytest.raises(ScenarioError, match="seed"):
            vec.reset(seed=bad)


def test_same_step_autoreset_returns_the_next_first_observation_and_the_final_one_in_info():
    from gymnasium.vector import AutoresetMode

    kwargs = {"overrides": {"simulation.duration": 0.01}, "frame_skip": 3}
    same = make_vec(2, autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
    nxt = make_vec(2, autoreset_mode="NextStep", **kwargs)
    assert same.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    same.reset(seed=3)
    nxt.reset(seed=3)
    for k in range(4):  # 10 samples in steps of 3: the fourth step (one sample) ends the episodes
        o_s, r_s, te_s, tr_s, i_s = same.step(np.full((2, 3), 0.2))
        o_n, r_n, te_n, tr_n, i_n = nxt.step(np.full((2, 3), 0.2))
        np.testing.assert_array_equal(r_s, r_n)
        assert (list(te_s), list(tr_s)) == (list(te_n), list(tr_n))
    assert tr_s.all() and i_s["_final_obs"].all()
    np.testing.assert_array_equal(i_s["final_obs"], o_n)  # the ended episode's last observation
    assert list(i_s["final_info"]["step"]) == [10, 10] and list(i_s["step"]) == [0, 0]
    o_n, r_n, *_ = nxt.step(np.zeros((2, 3)))  # next-step: this step resets; same-step already did
    np.testing.assert_array_equal(o_s, o_n)
    assert np.all(r_n == 0.0)


def test_disabled_autoreset_needs_a_reset_mask():
    vec = make_vec(3, overrides={"simulation.duration": 0.005}, autoreset_mode="Disabled")
    vec.reset(seed=1)
    for _ in range(5):
        obs, reward, terminated, truncated, info = vec.step(np.zeros((3, 3)))
    assert truncated.all()
    with pytest.raises(gym.error.ResetNeeded, match="reset_mask"):
        vec.step(np.zeros((3, 3)))
    mask = np.array([True, False, True])
    obs2, info = vec.reset(options={"reset_mask": mask})
    assert list(info["step"]) == [0, 5, 0] and list(info["episode_index"]) == [3, 1, 4]
    np.testing.assert_array_equal(obs2[1], obs[1])
    for bad in (np.array([1, 0, 1]), np.array([False] * 3), [True, False, True], np.ones(2, bool)):
        with pytest.raises(ScenarioError, match="reset_mask"):
            vec.reset(options={"reset_mask": bad})


def test_vector_max_episode_steps():
    vec = make_vec(2, overrides=SHORT)  # make_vec passes the registration's 40,000: the duration ends first
    assert vec.unwrapped.max_episode_steps == 40_000
    vec = make_vec(2, overrides=SHORT, max_episode_steps=4, frame_skip=2)
    vec.reset(seed=0)
    flags = [bool(vec.step(np.zeros((2, 3)))[3].all()) for _ in range(4)]
    assert flags == [False, False, False, True]


def test_normalize_observation_single_and_vector():
    """NormalizeObservation's running mean is the mean of the raw observations it saw (summed here)."""
    from gymnasium.wrappers import NormalizeObservation
    from gymnasium.wrappers.vector import NormalizeObservation as VectorNormalizeObservation

    raw_env = gym.make("auv_mujoco/Tracking-v0", overrides=SHORT, frame_skip=5)
    env = NormalizeObservation(gym.make("auv_mujoco/Tracking-v0", overrides=SHORT, frame_skip=5))
    raw = [raw_env.reset(seed=2)[0]]
    normalised = [env.reset(seed=2)[0]]
    for _ in range(10):
        raw.append(raw_env.step(np.full(3, 0.5))[0])
        normalised.append(env.step(np.full(3, 0.5))[0])
    raw = np.array(raw)
    # RunningMeanStd starts from a pseudo-count of 1e-4 at mean 0
    np.testing.assert_allclose(env.obs_rms.mean, raw.sum(axis=0) / (len(raw) + 1e-4), rtol=1e-9, atol=1e-12)
    var = env.obs_rms.var
    np.testing.assert_allclose(normalised[-1], (raw[-1] - env.obs_rms.mean) / np.sqrt(var + 1e-8), rtol=1e-6, atol=1e-6)
    vec = VectorNormalizeObservation(make_vec(2, overrides=SHORT, frame_skip=5))
    obs, _ = vec.reset(seed=0)
    for _ in range(5):
        obs = vec.step(np.zeros((2, 3)))[0]
    assert obs.shape == (2, 17) and np.all(np.isfinite(obs))


def test_record_video_plays_in_simulated_time(tmp_path):
    pytest.importorskip("moviepy", reason="RecordVideo writes with moviepy (pip install moviepy), not installed")
    import imageio.v3 as iio
    from gymnasium.wrappers import RecordVideo

    env = gym.make(
        "auv_mujoco/Tracking-v0",
        overrides={"simulation.duration": 0.5},
        frame_skip=50,
        render_mode="rgb_array",
        render_options={"width": 160, "height": 120},
    )
    env = RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda i: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(3))
        done = terminated or truncated
    env.close()
    videos = sorted((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1
    meta = iio.immeta(videos[0], plugin="pyav") if _has_pyav() else iio.immeta(videos[0])
    assert meta["fps"] == pytest.approx(20.0, rel=1e-3)  # 1 / (50 x 1 ms): 0.5 s of simulation plays 0.5 s
    frames = iio.imread(videos[0])
    assert frames.shape[0] >= 10  # one a step (and the reset frame, where the wrapper writes it)


def _has_pyav():
    try:
        import av  # noqa: F401
    except ImportError:
        return False
    return True


# --------------------------------------------------------------------- stable-baselines3 (extra "rl")
def test_sb3_check_env():
    pytest.importorskip("stable_baselines3", reason="stable-baselines3 is the optional extra 'rl' (not installed)")
    from stable_baselines3.common.env_checker import check_env

    env = gym.make("auv_mujoco/Tracking-v0", overrides=SHORT, frame_skip=5, dtype="float32")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, warn=True)
    assert [str(w.message) for w in caught if "infinity" not in str(w.message).lower()] == []


def test_sb3_vec_env_is_the_vector_env_with_same_step_autoreset():
    pytest.importorskip("stable_baselines3", reason="stable-baselines3 is the optional extra 'rl' (not installed)")
    from stable_baselines3.common.vec_env import VecEnv

    from auv_mujoco.envs.sb3 import SB3VecEnv

    kwargs = {"overrides": {"simulation.duration": 0.01}, "frame_skip": 3, "dtype": "float32"}
    venv = SB3VecEnv(2, **kwargs)
    assert isinstance(venv, VecEnv)
    venv.seed(5)
    obs = venv.reset()
    ref = make_vec(2, autoreset_mode="SameStep", **kwargs)
    o_ref, _ = ref.reset(seed=[5, 6])
    np.testing.assert_array_equal(obs, o_ref)
    for _ in range(4):
        venv.step_async(np.full((2, 3), 0.1, np.float32))
        obs, reward, dones, infos = venv.step_wait()
        o_ref, r_ref, te, tr, i_ref = ref.step(np.full((2, 3), 0.1, np.float32))
        np.testing.assert_array_equal(obs, o_ref)
        np.testing.assert_array_equal(reward, r_ref.astype(np.float32))
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    np.testing.assert_array_equal(np.array([i["terminal_observation"] for i in infos]), i_ref["final_obs"])


def test_sb3_ppo_learns_a_few_steps():
    pytest.importorskip("stable_baselines3", reason="stable-baselines3 is the optional extra 'rl' (not installed)")
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    from auv_mujoco.envs.sb3 import SB3VecEnv

    venv = VecMonitor(SB3VecEnv(2, overrides={"simulation.duration": 0.5}, frame_skip=50, dtype="float32"))
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, n_epochs=1, device="cpu", seed=0)
    model.learn(64)
    assert model.num_timesteps >= 64 and len(model.ep_info_buffer) >= 2  # episodes of 10 steps ended


def test_a_time_limit_cutting_an_episode_short_is_said(monkeypatch):
    """The registration's TimeLimit (40,000 steps) would end a longer episode early without a word: the env
    says so at the next reset. Stood in for here by a limit of 5 steps taken as the registration's."""
    import auv_mujoco.envs.tracking as tracking

    env = gym.make("auv_mujoco/Tracking-v0", overrides=SHORT, max_episode_steps=5)
    env.reset(seed=0)
    for _ in range(5):
        truncated = env.step(np.zeros(3))[3]
    assert truncated  # by TimeLimit, at 5 of the episode's 50 steps
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset()  # a limit the caller chose (not the registration's): nothing to say
    monkeypatch.setattr(tracking, "DEFAULT_EPISODE_STEPS", 5)
    for _ in range(5):
        env.step(np.zeros(3))
    with pytest.warns(UserWarning, match="max_episode_steps=50"):
        env.reset()


def test_paper_policy_needs_the_papers_sampling_period():
    from auv_mujoco.envs.policies import PaperPolicy, PDPolicy

    with pytest.raises(ScenarioError, match="frame_skip"):
        PaperPolicy(gym.make("auv_mujoco/Tracking-v0", overrides=SHORT, frame_skip=5))
    assert PDPolicy(gym.make("auv_mujoco/Tracking-v0", overrides=SHORT, frame_skip=5)).dt == pytest.approx(0.005)


def test_sb3_make_vec_env_with_the_registered_id():
    # issue 30: SB3's PPO through make_vec_env crashed at its first log line (the env's info["episode"])
    pytest.importorskip("stable_baselines3", reason="stable-baselines3 is the optional extra 'rl' (not installed)")
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env(
        "auv_mujoco/Tracking-v0",
        n_envs=2,
        env_kwargs={"overrides": {"simulation.duration": 0.5}, "frame_skip": 50, "dtype": "float32"},
    )
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, n_epochs=1, device="cpu", seed=0, verbose=1)
    model.learn(48)
    assert len(model.ep_info_buffer) >= 2 and all(info["l"] == 10 for info in model.ep_info_buffer)
