"""A batch (auv_mujoco.engine.batch) against single runs (simulation.simulate).

A batch member must be the single run with the same initial state, seed and
disturbance phase: the same log bit for bit (both are the compiled kernel
``auv_mujoco.engine.kernel.run_chunk``, over N runs or over one, so there is no
tolerance), the same failure time, channel and message, and the same
summary (the batch reduces it window by window, in another summation order:
rel 1e-9).  With numpy's default settings: no environment variable.
"""

from __future__ import annotations

import numpy as np
import pytest

from auv_mujoco.controllers.guidance import target_point
from auv_mujoco.engine import metrics
from auv_mujoco.engine.batch import RunSet, simulate_batch
from auv_mujoco.engine.results import Results
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies.montecarlo import DrawRanges, draw_runs

# The repair options of PaperParams set explicitly (not read from the default
# scenario, which is being changed): with them some random draws track and
# others fail within a second, so both paths are exercised.
TRACKING = [
    'controller.guidance.los_sign="target-ahead"',
    "controller.guidance.lookahead=2.0",
    "controller.guidance.rho_d=2.0",
    'controller.bound.bound_init="scaled"',
    "controller.virtual_control.alpha_limits=[2, 1, 1]",
    'uncertainty.mode="random"',
    "uncertainty.delta=1.0",
    # the never-stop mechanisms off, so that the failure paths stay exercised
    # (tests/test_never_stop.py runs the batch with them on)
    "controller.bound.bound_margin=1.0",
    "controller.virtual_control.turn_first=[-inf, -inf]",
    "controller.virtual_control.gain_floor=0.0",
    "controller.guidance.lookahead_speed_gain=0.0",
    "controller.guidance.along_track=false",
    "controller.surge.surge_min=-inf",
    "controller.guidance.lookahead_final=2.0",
    "controller.guidance.lookahead_tau=inf",
]


def _scenario(duration, extra=()):
    return load_scenario(None, TRACKING + [f"simulation.duration={duration}"] + list(extra))


def _runs(scenario, n):
    runs = draw_runs(scenario, n, DrawRanges(), seed=3)
    return runs


def _abeam_run(scenario):
    """A run whose LOS gain L_u is 0 at t = 0 (target exactly abeam): it must
    fail at t = 0 in channel u with nothing logged, in both loops."""
    ref = scenario.reference.sample(0.0)
    pt = target_point(ref, scenario.controller.params.guidance.lookahead)[0]
    return RunSet(
        np.array([[pt[0], pt[1] - 1.0, pt[2], 0.0, 0.0]]),
        np.zeros((1, 5)),
        np.array([5]),
        np.array([1.0]),
        np.array([99]),
    )


def _pitch_run(scenario):
    """A run that starts at theta = 1.565 rad pitching up at 10 rad/s: the plant
    reaches |theta| = pi/2 over the first period (a plant failure at dt)."""
    eta = np.array([list(scenario.initial.eta[:3]) + [1.565, 0.0]])
    return RunSet(eta, np.array([[0.0, 0.0, 0.0, 10.0, 0.0]]), np.array([1]), np.array([0.0]), np.array([98]))


def _concat(*sets):
    return RunSet(*(np.concatenate([getattr(a, k) for a in sets]) for k in ("eta0", "nu0", "seed", "phase", "index")))


def _flat(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def _assert_summaries_equal(single: dict, batch: dict, skip=("wall_time_s", "failure.reason")):
    a, b = _flat(single), _flat(batch)
    assert set(a) == set(b)
    for key in a:
        if key in skip:
            continue
        x, y = a[key], b[key]
        if isinstance(x, float) and isinstance(y, float):
            # sums are accumulated in a different order (windows vs numpy's
            # pairwise sum over the whole run): a few ulp per term
            assert y == pytest.approx(x, rel=1e-9, abs=1e-12), key
        else:
            assert x == y, key


@pytest.fixture(scope="module")
def exact_comparison():
    sc = _scenario(1.2)
    runs = _concat(_runs(sc, 4), _abeam_run(sc), _pitch_run(sc))
    batch = simulate_batch(sc, runs, log_every=1)
    out = []
    for i in range(runs.n):
        single = simulate(runs.member_scenario(sc, i))
        member = batch.member(i)
        out.append(
            dict(
                shape=[single.log.shape, member.log.shape],
                equal=single.log.shape == member.log.shape and np.array_equal(single.log, member.log),
                failures=[single.failure, batch.failures[i]],
                summaries=[single.summary(), batch.summaries[i]],
            )
        )
    return out


def test_batch_member_equals_single_run(exact_comparison):
    outcomes = set()
    for run in exact_comparison:
        single_shape, member_shape = run["shape"]
        assert single_shape == member_shape  # same number of logged samples (same failure sample)
        # the same compiled function on the same inputs: bit for bit
        assert run["equal"]
        outcomes.add(run["failures"][0] is None)
    # the draws must exercise both a completed and a failed run, or the test proves less
    assert outcomes == {True, False}


def test_batch_failure_time_and_channel_match_single_run(exact_comparison):
    for run in exact_comparison:
        single, batch = run["failures"]
        assert (single is None) == (batch is None)
        if single is not None:
            assert batch["time"] == pytest.approx(single["time"], abs=1e-12)
            assert batch["channel"] == single["channel"]
    abeam = exact_comparison[-2]["failures"]
    assert abeam[0]["time"] == 0.0 and abeam[0]["channel"] == "u" and abeam[1]["channel"] == "u"
    pitch = exact_comparison[-1]["failures"]
    dt = _scenario(0.01).simulation.dt
    assert pitch[0]["channel"] == "plant" and pitch[0]["time"] == pytest.approx(dt, abs=1e-15)
    assert pitch[1] == pitch[0]  # the plant's message is reproduced exactly


def test_batch_summary_equals_single_run_summary(exact_comparison):
    for run in exact_comparison:
        _assert_summaries_equal(*run["summaries"])


def test_streamed_summaries_equal_summarize_of_full_log():
    # The batch computes summaries from window reductions; summarize() of the
    # same batch's full-rate log (log_every = 1) is an independent computation.
    # T_c = 0.4 s so that the "after T_c" metrics are defined within 1.2 s;
    # WINDOW = 256 samples, so several windows and a partial one are reduced.
    sc = _scenario(1.2, ["controller.Tc=0.4", 'capture.mode="off"'])  # the compiled batch's own reductions
    runs = _concat(_runs(sc, 5), _abeam_run(sc), _pitch_run(sc))
    batch = simulate_batch(sc, runs, log_every=1)
    assert any(f is None for f in batch.failures) and any(f is not None for f in batch.failures)
    assert batch.summaries[-2]["samples"] == 0  # the abeam run: nothing logged
    assert batch.summaries[-1]["samples"] == 1  # the pitch run: sample 0 logged, then the plant failed
    for i in range(runs.n):
        m = batch.member(i)
        plain = Results(
            log=m.log, layout=m.layout, scenario=m.scenario, failure=m.failure, wall_time_s=m.wall_time_s, plant=m.plant
        )
        _assert_summaries_equal(metrics.summarize(plain), batch.summaries[i], skip=("wall_time_s",))


def test_decimated_log_is_the_full_log_subsampled():
    sc = _scenario(0.5)
    runs = _runs(sc, 3)
    full = simulate_batch(sc, runs, log_every=1)
    every = 7
    dec = simulate_batch(sc, runs, log_every=every)
    for i in range(runs.n):
        f, d = full.member(i), dec.member(i)
        # same computation, only fewer rows kept: exactly equal
        np.testing.assert_array_equal(d.log, f.log[::every][: d.log.shape[0]])
        assert d.summary() == dec.summaries[i]
    # the summaries do not depend on the decimation (they are computed at full rate)
    for a, b in zip(full.summaries, dec.summaries):
        _assert_summaries_equal(a, b)


def test_batch_rejects_bad_log_every_and_runs_mujoco_members_one_by_one():
    from auv_mujoco.base.errors import ScenarioError

    sc = _scenario(0.01)
    mujoco = sc.with_overrides(["plant.name=mujoco"])
    runs = _runs(mujoco, 2)
    batch = simulate_batch(mujoco, runs, log_every=1)
    assert batch.plant == "MujocoPlant"
    for i in range(runs.n):
        np.testing.assert_array_equal(batch.member(i).log, simulate(runs.member_scenario(mujoco, i)).log)
    with pytest.raises(ScenarioError, match="log_every"):
        simulate_batch(sc, log_every=0)


@pytest.mark.parametrize("plant", ["ode", "mujoco"])
def test_remus_batch_member_equals_single_run(plant):
    """REMUS 100 is not the paper vehicle's kernel: its batch runs member by member, each by the loop of its
    single run (kernel.remus_chunk on the analytic plant), so bit for bit (it raised KeyError: 'remus100')."""
    sc = load_scenario("remus100-tracking", ["simulation.duration=0.5", f'plant.name="{plant}"'])
    runs = draw_runs(sc, 2, DrawRanges(), seed=3)
    batch = simulate_batch(sc, runs, log_every=1)
    for i in range(runs.n):
        single = simulate(runs.member_scenario(sc, i))
        assert single.failure is None and single.samples == sc.simulation.n_steps + 1
        assert batch.failures[i] is None
        np.testing.assert_array_equal(batch.member(i).log, single.log)
        assert batch.summaries[i] == {**single.summary(), "wall_time_s": batch.summaries[i]["wall_time_s"]}
    assert not np.array_equal(batch.member(0).log, batch.member(1).log)  # two different draws


@pytest.mark.parametrize(
    "trigger",
    [
        {"name": "periodic", "every": 3},
        {"name": "dynamic-threshold"},
        {"name": "fixed-threshold"},
        {"name": "relative-threshold"},
    ],
)
def test_other_triggers_batch_member_equals_single_run(trigger):
    # the other registered triggers through the same kernel
    from auv_mujoco.schema.scenario import build_scenario

    raw = _scenario(0.8).to_dict()
    raw["trigger"] = trigger
    sc = build_scenario(raw)
    runs = _runs(sc, 3)
    batch = simulate_batch(sc, runs, log_every=1)
    for i in range(runs.n):
        single = simulate(runs.member_scenario(sc, i))
        np.testing.assert_array_equal(single.log, batch.member(i).log)
        _assert_summaries_equal(single.summary(), batch.summaries[i])


def test_batch_uncertainty_stream_equals_the_single_runs_streams():
    from auv_mujoco.components.uncertainty import UncertaintyStream

    # 600 seeds: the batch draws in windows of 256 samples, a single run in
    # blocks of 4096; numpy's generator makes K draws of 11 equal to K
    # successive draws of 11, so the numbers must be identical, not close
    seeds = list(range(100, 700))
    batch = UncertaintyStream("random", 0.7, seeds)
    singles = {j: UncertaintyStream("random", 0.7, seeds[j]) for j in (0, 1, 377, 599)}
    rows = np.concatenate([batch.rows(k0, k0 + 256) for k0 in range(0, 5120, 256)], axis=1)
    for k in range(5120):  # crosses a single run's block boundary (4096)
        for j, stream in singles.items():
            assert tuple(rows[j, k].tolist()) == stream.draw(k)
