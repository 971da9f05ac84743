"""Issue 31, class 7: the environments under careless or hostile calls.  Every bad option, seed or
action raises ScenarioError naming it and what is allowed (never a raw TypeError, AttributeError or a
silently dropped imaginary part); calls out of order raise Gymnasium's ResetNeeded with a sentence;
copies (deepcopy, pickle) go on exactly as the original.  The cases are drawn from the class
(Hypothesis), not one example each."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import auv_mujoco  # noqa: F401
from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.studies.montecarlo import DrawRanges

SHORT = {"simulation.duration": 0.02}
DRAW_KEYS = tuple(DrawRanges.__dataclass_fields__)
HYPOTHESIS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

# any value a script might pass where an option, a seed or a range is expected
anything = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.complex_numbers()
    | st.text(max_size=5)
    | st.binary(max_size=3),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner, max_size=3),
    max_leaves=6,
)


@pytest.fixture(scope="module")
def env():
    return gym.make("auv_mujoco/Tracking-v0", overrides=SHORT).unwrapped


@pytest.fixture(scope="module")
def vec():
    return gym.make_vec("auv_mujoco/Tracking-v0", num_envs=2, vectorization_mode="vector_entry_point", overrides=SHORT)


def _valid_draw(draw):
    """An independent reading of the documented draw table: known keys, each a finite number >= 0."""
    if draw is None:
        return True
    if not isinstance(draw, dict) or not set(draw) <= set(DRAW_KEYS):
        return False
    return all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) and v >= 0 for v in draw.values()
    )


@HYPOTHESIS
@given(
    options=st.none()
    | anything
    | st.dictionaries(
        st.sampled_from(["nominal", "draw", "Nominal", "seed", ""]),
        anything | st.dictionaries(st.sampled_from(DRAW_KEYS + ("yaww",)), anything, max_size=3),
        max_size=3,
    )
)
def test_reset_options_of_any_shape(env, options):
    try:
        env.reset(seed=0, options=options)
    except ScenarioError as err:
        assert err.field.startswith("options") or err.field.startswith("draw."), err
        assert str(err.allowed)
        if not isinstance(options, dict):
            assert err.field == "options"
        elif not set(options) <= {"nominal", "draw"}:
            assert err.field == "options" and "'nominal'" in err.allowed and "'draw'" in err.allowed
        return
    # accepted: then it was a valid option table by the documented rules
    assert options is None or isinstance(options, dict)
    options = options or {}
    assert set(options) <= {"nominal", "draw"}
    assert isinstance(options.get("nominal", False), bool)
    draw = options.get("draw")
    assert _valid_draw(draw) or (isinstance(draw, (list, tuple)) and all(isinstance(x, str) for x in draw)), draw


def test_the_issue_example_names_the_option(env):
    with pytest.raises(ScenarioError, match=r"options\.draw = \[1\].*table of draw ranges"):
        env.reset(options={"draw": [1]})
    with pytest.raises(ScenarioError, match=r"options\.nominal = 'yes'"):
        env.reset(options={"nominal": "yes"})


@HYPOTHESIS
@given(seed=anything | st.integers(-5, 2**40))
def test_reset_seed_of_any_type(env, vec, seed):
    good = seed is None or (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0)
    for target in (env, vec):
        vector_list = target is vec and isinstance(seed, list) and len(seed) == 2
        vector_good = vector_list and all(
            s is None or (isinstance(s, int) and not isinstance(s, bool) and s >= 0) for s in seed
        )
        try:
            target.reset(seed=seed)
        except ScenarioError as err:
            assert err.field == "seed" and not (good or vector_good), err
        else:
            assert good or vector_good, seed


def _real_finite(arr):
    return arr.dtype.kind in "iuf" and np.all(np.isfinite(arr.astype(np.float64)))


actions = (
    hnp.arrays(
        dtype=st.sampled_from([np.float64, np.float32, np.int64, np.complex128, np.bool_, np.dtype("U3")]),
        shape=hnp.array_shapes(min_dims=0, max_dims=2, min_side=0, max_side=4) | st.just((3,)),
    )
    | anything
)


@HYPOTHESIS
@given(action=actions)
def test_single_env_actions_of_any_kind(env, action):
    env.reset(seed=1)
    try:
        arr = np.asarray(action)
    except (TypeError, ValueError):
        arr = None
    good = arr is not None and arr.shape == (3,) and _real_finite(arr)
    try:
        env.step(action)
    except ScenarioError as err:
        assert err.field == "action" and not good, err
        assert "real" in err.allowed
    else:
        assert good, action


@HYPOTHESIS
@given(actions=hnp.arrays(dtype=st.sampled_from([np.float64, np.complex128, np.int32, np.bool_]), shape=(2, 3)))
def test_vector_env_actions_complex_refused(vec, actions):
    vec.reset(seed=0)
    good = _real_finite(actions)
    try:
        vec.step(actions)
    except ScenarioError as err:
        assert err.field == "actions" and not good, err
    else:
        assert good


def test_complex_action_with_zero_imaginary_part_is_refused_too(env, vec):
    # numpy would cast it to float with a warning only: the imaginary part would vanish silently
    env.reset(seed=0)
    with pytest.raises(ScenarioError, match="action"):
        env.step(np.array([0.1 + 0j, 0.0, 0.0]))
    vec.reset(seed=0)
    with pytest.raises(ScenarioError, match="actions"):
        vec.step(np.full((2, 3), 0.5 + 0.5j))


@pytest.mark.parametrize("env_id", ["auv_mujoco/Tracking-v0", "auv_mujoco/TrackingMuJoCo-v0"])
def test_calls_out_of_order(env_id):
    env = gym.make(env_id, overrides=SHORT).unwrapped
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.episode_results()
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.step(np.zeros(3))
    env.reset(seed=0)
    env.step(np.zeros(3))
    env.close()
    with pytest.raises(gym.error.ResetNeeded, match="closed"):
        env.step(np.zeros(3))
    assert env.episode_results().samples == 1  # what it had is still there
    env.close()  # twice is fine
    obs, info = env.reset(seed=0)  # and a closed env starts again
    assert info["step"] == 0 and np.all(np.isfinite(obs))
    env.step(np.zeros(3))


@pytest.mark.parametrize("env_id", ["auv_mujoco/Tracking-v0", "auv_mujoco/TrackingMuJoCo-v0"])
@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_copies_go_on_exactly_as_the_original(env_id, how):
    env = gym.make(env_id, scenario="paper-random", overrides={"simulation.duration": 0.2})
    rng = np.random.default_rng(3)
    env.reset(seed=4)
    for _ in range(37):
        env.step(rng.uniform(-1, 1, 3))
    twin = copy.deepcopy(env) if how == "deepcopy" else pickle.loads(pickle.dumps(env))
    for _ in range(60):
        a = rng.uniform(-1, 1, 3)
        x, y = env.step(a), twin.step(a)
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:4] == y[1:4]
    np.testing.assert_array_equal(env.unwrapped.episode_results().log, twin.unwrapped.episode_results().log)
    # a fresh env copies too, and the copy of the vector env steps as the original
    fresh = gym.make(env_id, overrides=SHORT)
    copy.deepcopy(fresh).reset(seed=0)
    if env_id.endswith("Tracking-v0"):
        vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", overrides=SHORT)
        vec.reset(seed=1)
        vtwin = copy.deepcopy(vec) if how == "deepcopy" else pickle.loads(pickle.dumps(vec))
        np.testing.assert_array_equal(vec.step(np.full((2, 3), 0.3))[0], vtwin.step(np.full((2, 3), 0.3))[0])


@HYPOTHESIS
@given(options=st.none() | anything | st.dictionaries(st.sampled_from(["reset_mask", "nominal", "x"]), anything))
def test_vector_reset_options_of_any_shape(vec, options):
    vec.reset(seed=0)
    try:
        vec.reset(options=options)
    except ScenarioError as err:
        assert err.field in ("options", "options.reset_mask"), err
        if isinstance(options, dict) and set(options) - {"reset_mask"}:
            assert err.field == "options" and "reset_mask" in err.allowed
    else:
        assert not options  # None or {}: a numpy bool mask is not among what the strategy draws
