"""Determinism and the random uncertainty of Section V's second study (NOTES 11-12).

Independent values: numpy's Generator drawn directly (the stream must be
exactly ``default_rng(seed).random((K, 11)) * delta`` in sample order,
whatever the internal block size), and a second simulation of the same
scenario.
"""

from __future__ import annotations

import numpy as np
import pytest

from auv_mujoco.components import uncertainty as unc
from auv_mujoco.components.uncertainty import N_DELTA, UncertaintyStream
from auv_mujoco.engine.simulation import simulate

K = 2 * unc._BLOCK + 37  # cross two block boundaries


def draws(stream, n):
    return np.array([stream.draw(k) for k in range(n)])


def test_random_stream_is_the_generator_in_sample_order():
    got = draws(UncertaintyStream("random", 1.0, 7), K)
    expect = np.random.default_rng(7).random((K, N_DELTA)) * 1.0
    assert np.array_equal(got, expect)


def test_random_delta_redrawn_at_every_sample():
    delta = 0.7
    got = draws(UncertaintyStream("random", delta, 11), K)
    assert got.min() >= 0.0 and got.max() <= delta
    # a fresh draw every sample: no two consecutive rows share a value (probability ~1e-12 each)
    assert np.all(got[1:] != got[:-1])
    # and uniform on [0, delta]: the mean of ~90k draws is delta/2 within 5 standard errors
    se = delta / np.sqrt(12 * got.size)
    assert abs(got.mean() - delta / 2) < 5 * se


def test_same_seed_same_stream_different_seed_different_stream():
    a = draws(UncertaintyStream("random", 1.0, 3), 300)
    b = draws(UncertaintyStream("random", 1.0, 3), 300)
    c = draws(UncertaintyStream("random", 1.0, 4), 300)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_batch_member_equals_single_run():
    seeds = [5, 9, 13]
    batch = UncertaintyStream("random", 1.0, seeds)
    singles = [UncertaintyStream("random", 1.0, s) for s in seeds]
    rows = np.concatenate([batch.rows(k0, k0 + 1000) for k0 in range(0, unc._BLOCK + 1000, 1000)], axis=1)
    for k in range(unc._BLOCK + 5):
        for j, single in enumerate(singles):
            assert tuple(rows[j, k].tolist()) == single.draw(k)


@pytest.mark.parametrize("mode,value", [("constant", 0.1), ("none", 0.0)])
def test_constant_modes(mode, value):
    got = draws(UncertaintyStream(mode, 0.1, 0), 10)
    assert np.all(got == value)


def test_out_of_order_draw_is_refused():
    s = UncertaintyStream("random", 1.0, 0)
    s.draw(0)
    with pytest.raises(ValueError):
        s.draw(unc._BLOCK + 10)


def test_same_seed_gives_identical_runs(repaired):
    sc = repaired.with_overrides(
        ['uncertainty.mode="random"', "uncertainty.delta=1.0", "simulation.duration=0.3", "simulation.seed=42"]
    )
    a = simulate(sc)
    b = simulate(sc)
    assert a.samples == b.samples == sc.simulation.n_steps + 1
    assert np.array_equal(a.log, b.log)  # bitwise
    c = simulate(sc.with_overrides(["simulation.seed=43"]))
    assert not np.array_equal(a["uncertainty"], c["uncertainty"])
    # the logged Delta is the stream's, row by row (Delta in force over each sample)
    assert np.array_equal(a["uncertainty"], draws(UncertaintyStream("random", 1.0, 42), a.samples))
