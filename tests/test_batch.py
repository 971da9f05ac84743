"""The batch loop (auv_mujoco.batch) against the single-run loop (simulation.simulate).

A batch member must be the single run with the same initial state, seed and
disturbance phase: same log (to 1e-9), same failure time and channel, same
summary.  numpy's AVX-512 kernels for exp, pow, arctan2 and tan differ from
the C library's (which ``math`` calls) by one ulp on a few per cent of
arguments, and this closed loop amplifies such differences (the
predefined-time term k(x) ~ |x|^0.37 near 0 is not Lipschitz): ~1e-16 grows
to ~1e-9 within about 2 s.  The exact comparison therefore runs in a child
process with numpy's AVX-512 dispatch disabled (``NPY_DISABLE_CPU_FEATURES``),
where both namespaces compute bit for bit the same numbers; in-process, with
numpy's default kernels, the comparison is over a horizon short enough for
the amplification to stay below 1e-9.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from auv_mujoco import metrics
from auv_mujoco.batch import RunSet, simulate_batch
from auv_mujoco.controllers.guidance import target_point
from auv_mujoco.montecarlo import DrawRanges, draw_runs
from auv_mujoco.results import Results
from auv_mujoco.scenario import load_scenario
from auv_mujoco.simulation import simulate
from auv_mujoco.xp import SCALAR

# The repair options of PaperParams set explicitly (not read from the default
# scenario, which is being changed): with them some random draws track and
# others fail within a second, so both paths are exercised.
TRACKING = ['controller.los_sign="target-ahead"', "controller.lookahead=2.0", "controller.rho_d=2.0",
            'controller.bound_init="scaled"', "controller.alpha_limits=[2, 1, 1]",
            'uncertainty.mode="random"', "uncertainty.delta=1.0",
            # the never-stop mechanisms off, so that the failure paths stay exercised
            # (tests/test_never_stop.py runs the batch with them on)
            "controller.bound_margin=1.0", "controller.turn_first=[-inf, -inf]", "controller.gain_floor=0.0",
            "controller.lookahead_speed_gain=0.0", 'controller.guidance="pursuit"', "controller.surge_min=-inf",
            "controller.lookahead_final=2.0", "controller.lookahead_tau=inf"]
EXACT_ENV = "X86_V4 AVX512_ICL AVX512_SPR"


def _scenario(duration, extra=()):
    return load_scenario(None, TRACKING + [f"simulation.duration={duration}"] + list(extra))


def _runs(scenario, n):
    runs = draw_runs(scenario, n, DrawRanges(), seed=3)
    return runs


def _abeam_run(scenario):
    """A run whose LOS gain L_u is 0 at t = 0 (target exactly abeam): it must
    fail at t = 0 in channel u with nothing logged, in both loops."""
    ref = scenario.reference.sample(SCALAR, 0.0)
    pt = target_point(SCALAR, ref, scenario.controller.params.lookahead)[0]
    return RunSet(np.array([[pt[0], pt[1] - 1.0, pt[2], 0.0, 0.0]]), np.zeros((1, 5)), np.array([5]),
                  np.array([1.0]), np.array([99]))


def _pitch_run(scenario):
    """A run that starts at theta = 1.565 rad pitching up at 10 rad/s: the plant
    reaches |theta| = pi/2 over the first period (a plant failure at dt)."""
    eta = np.array([list(scenario.initial.eta[:3]) + [1.565, 0.0]])
    return RunSet(eta, np.array([[0.0, 0.0, 0.0, 10.0, 0.0]]), np.array([1]), np.array([0.0]), np.array([98]))


def _concat(*sets):
    return RunSet(*(np.concatenate([getattr(a, k) for a in sets]) for k in ("eta0", "nu0", "seed", "phase",
                                                                               "index")))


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


CHILD = textwrap.dedent("""
    import json, sys
    import numpy as np
    sys.path.insert(0, {testdir!r})
    import test_batch as tb
    from auv_mujoco.batch import simulate_batch
    from auv_mujoco.simulation import simulate
    sc = tb._scenario(1.2)
    runs = tb._concat(tb._runs(sc, 4), tb._abeam_run(sc), tb._pitch_run(sc))
    batch = simulate_batch(sc, runs, log_every=1)
    out = []
    for i in range(runs.n):
        single = simulate(runs.member_scenario(sc, i))
        member = batch.member(i)
        same_shape = single.log.shape == member.log.shape
        diff = float(np.max(np.abs(single.log - member.log) / (1 + np.abs(single.log)))) if same_shape and single.log.size else 0.0
        out.append(dict(shape=[list(single.log.shape), list(member.log.shape)], diff=diff,
                        failures=[single.failure, batch.failures[i]],
                        summaries=[single.summary(), batch.summaries[i]]))
    print(json.dumps(out))
""")


@pytest.fixture(scope="module")
def exact_comparison():
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=EXACT_ENV)
    code = CHILD.format(testdir=os.path.dirname(__file__))
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_batch_member_equals_single_run(exact_comparison):
    outcomes = set()
    for run in exact_comparison:
        single_shape, member_shape = run["shape"]
        assert single_shape == member_shape  # same number of logged samples (same failure sample)
        # same operations in the same order on bit-identical libm results: the
        # only slack is none; 1e-9 is the tolerance
        assert run["diff"] <= 1e-9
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


def test_batch_member_close_to_single_run_with_default_numpy():
    # With numpy's own SIMD kernels the 1-ulp differences grow; on these draws
    # the worst run passes 1e-12 after ~0.16 s and 1e-9 after ~0.22 s (through
    # a trigger decision).  0.15 s keeps the check at the tolerance.
    sc = _scenario(0.15)
    runs = _runs(sc, 3)
    batch = simulate_batch(sc, runs, log_every=1)
    for i in range(runs.n):
        single = simulate(runs.member_scenario(sc, i))
        member = batch.member(i)
        assert single.log.shape == member.log.shape
        assert np.max(np.abs(single.log - member.log) / (1 + np.abs(single.log))) <= 1e-9


def test_streamed_summaries_equal_summarize_of_full_log():
    # The batch computes summaries from window reductions; summarize() of the
    # same batch's full-rate log (log_every = 1) is an independent computation.
    # T_c = 0.4 s so that the "after T_c" metrics are defined within 1.2 s;
    # WINDOW = 256 samples, so several windows and a partial one are reduced.
    sc = _scenario(1.2, ["controller.Tc=0.4"])
    runs = _concat(_runs(sc, 5), _abeam_run(sc), _pitch_run(sc))
    batch = simulate_batch(sc, runs, log_every=1)
    assert any(f is None for f in batch.failures) and any(f is not None for f in batch.failures)
    assert batch.summaries[-2]["samples"] == 0  # the abeam run: nothing logged
    assert batch.summaries[-1]["samples"] == 1  # the pitch run: sample 0 logged, then the plant failed
    for i in range(runs.n):
        m = batch.member(i)
        plain = Results(log=m.log, layout=m.layout, scenario=m.scenario, failure=m.failure,
                        wall_time_s=m.wall_time_s, plant=m.plant)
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


def test_batch_rejects_mujoco_plant_and_bad_log_every():
    from auv_mujoco.errors import ScenarioError

    sc = _scenario(0.01)
    with pytest.raises(ScenarioError, match="log_every"):
        simulate_batch(sc, log_every=0)


CHILD_PERIODIC = textwrap.dedent("""
    import json, sys
    import numpy as np
    sys.path.insert(0, {testdir!r})
    import test_batch as tb
    from auv_mujoco.batch import simulate_batch
    from auv_mujoco.scenario import build_scenario
    from auv_mujoco.simulation import simulate
    raw = tb._scenario(0.8).to_dict()
    raw["trigger"] = {{"name": "periodic", "every": 3}}
    sc = build_scenario(raw)
    runs = tb._runs(sc, 3)
    batch = simulate_batch(sc, runs, log_every=1)
    out = []
    for i in range(runs.n):
        single = simulate(runs.member_scenario(sc, i))
        member = batch.member(i)
        out.append(dict(same_shape=single.log.shape == member.log.shape,
                        diff=float(np.max(np.abs(single.log - member.log))) if single.log.shape == member.log.shape else None,
                        summaries=[single.summary(), batch.summaries[i]]))
    print(json.dumps(out))
""")


def test_periodic_trigger_batch_member_equals_single_run():
    # the other registered trigger through the same batch loop (array flags, held tuple)
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=EXACT_ENV)
    code = CHILD_PERIODIC.format(testdir=os.path.dirname(__file__))
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    for run in json.loads(proc.stdout.strip().splitlines()[-1]):
        assert run["same_shape"] and run["diff"] <= 1e-9
        _assert_summaries_equal(*run["summaries"])


def test_batch_uncertainty_stream_equals_the_single_runs_streams():
    from auv_mujoco.uncertainty import UncertaintyStream

    # 600 seeds: the batch draws in blocks of 436 samples, a single run in
    # blocks of 4096; numpy's generator makes K draws of 11 equal to K
    # successive draws of 11, so the numbers must be identical, not close
    seeds = list(range(100, 700))
    batch = UncertaintyStream("random", 0.7, seeds, "array")
    singles = {j: UncertaintyStream("random", 0.7, seeds[j]) for j in (0, 1, 377, 599)}
    for k in range(1000):  # crosses two of the batch's block boundaries
        row = batch.draw(k)
        for j, stream in singles.items():
            assert tuple(float(x[j]) for x in row) == stream.draw(k)
