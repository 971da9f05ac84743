"""The confidence intervals of the acceptance tier (auv_mujoco/base/intervals.py).

Checked against independent computations: the Wilson interval is the set of
p that the score test does not reject, solved here with sympy; the ranks of
the median's interval against binomial sums in exact rationals; both
intervals' coverage by simulation.  The envelope tier reports them.
"""

from __future__ import annotations

import functools
import math
from fractions import Fraction

import numpy as np
import pytest
import sympy

from auv_mujoco.base.intervals import median_interval, median_ranks, wilson_interval
from auv_mujoco.studies.acceptance import envelope_intervals, envelope_markdown, judge_envelope

Z95 = 1.959963984540054


@pytest.mark.parametrize("k, n", [(984, 1000), (990, 1000), (1, 20), (13, 37), (500, 1000)])
def test_wilson_is_the_set_the_score_test_does_not_reject(k, n):
    p = sympy.Symbol("p", real=True)
    # |k/n - p| = z sqrt(p (1 - p) / n)  <=>  (k/n - p)^2 n = z^2 p (1 - p): the interval's two ends
    roots = sorted(
        float(r) for r in sympy.solve(sympy.Eq((sympy.Rational(k, n) - p) ** 2 * n, Z95**2 * p * (1 - p)), p)
    )
    low, high = wilson_interval(k, n)
    assert low == pytest.approx(roots[0], abs=1e-12)
    assert high == pytest.approx(roots[1], abs=1e-12)


def test_wilson_at_the_ends_and_without_runs():
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0
    # k = 0: the upper end solves n p = z^2 (1 - p), p = z^2 / (n + z^2)
    assert wilson_interval(0, 10)[1] == pytest.approx(Z95**2 / (10 + Z95**2), abs=1e-12)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(11, 10)
    with pytest.raises(ValueError):
        wilson_interval(1, 10, level=1.0)


@functools.cache
def _wilson(k, n):  # each interval once for all p (scipy's binomtest computes a p-value too: ~2 ms each)
    return wilson_interval(k, n)


@pytest.mark.parametrize("p", [0.5, 0.9, 0.984, 0.99, 0.995])
def test_wilson_covers_the_share_about_95_percent_of_the_time(p):
    """The exact coverage sum_k P(k) [p in CI(k)] (binomial weights from log-gamma), and a simulation."""
    n = 1000
    log_pmf = [
        math.lgamma(n + 1) - math.lgamma(k + 1) - math.lgamma(n - k + 1) + k * math.log(p) + (n - k) * math.log1p(-p)
        for k in range(n + 1)
    ]
    # the counts of weight below e^-60 (1e-26) add nothing to the sums below: their intervals are not computed
    inside = [w > -60 and _wilson(k, n)[0] <= p <= _wilson(k, n)[1] for k, w in enumerate(log_pmf)]
    exact = sum(math.exp(w) for w, hit in zip(log_pmf, inside) if hit)
    # Wilson's coverage oscillates about the nominal level with k's lattice: within 2 points at n = 1000
    assert abs(exact - 0.95) <= 0.02
    rng = np.random.default_rng(11)
    reps = 4000
    hits = sum(inside[k] for k in rng.binomial(n, p, size=reps))
    assert abs(hits / reps - exact) <= 4 * math.sqrt(exact * (1 - exact) / reps)


@pytest.mark.parametrize("n", [6, 7, 10, 25, 100, 1000])
def test_the_medians_ranks_are_the_narrowest_with_95_percent(n):
    def coverage(j):  # P(j <= B <= n - j), B ~ Binomial(n, 1/2), in exact rationals
        return sum(Fraction(math.comb(n, i), 2**n) for i in range(j, n - j + 1))

    j, k = median_ranks(n)
    assert j + k == n + 1
    assert coverage(j) >= Fraction(95, 100)
    assert j == n // 2 + 1 or coverage(j + 1) < Fraction(95, 100)  # one step narrower falls short


def test_too_few_runs_give_no_interval():
    assert median_ranks(5) is None  # [X_(1), X_(5)] covers only 1 - 2/32
    assert median_interval([1.0, 2.0, 3.0]) == (-math.inf, math.inf)


def test_the_median_interval_covers_the_median_at_least_95_percent_of_the_time():
    rng = np.random.default_rng(5)
    n, reps, median = 101, 4000, math.log(2.0)  # exponential(1): median ln 2
    hits = 0
    for _ in range(reps):
        low, high = median_interval(rng.exponential(1.0, n))
        hits += low <= median <= high
    j, _ = median_ranks(n)
    exact = float(sum(Fraction(math.comb(n, i), 2**n) for i in range(j, n - j + 1)))
    assert abs(hits / reps - exact) <= 4 * math.sqrt(exact * (1 - exact) / reps)


def _row(settle, completed=True):
    return {
        "completed": completed,
        "distance_to_reference.settling_time": settle,
        "bound_violations": 0,
        "reverse_fraction_after_tc": 0.0,
        "net_yaw_turns": 0.0,
        "reference_turns": 0.0,
    }


def test_the_envelope_tier_reports_both_intervals():
    rng = np.random.default_rng(3)
    settle = list(rng.uniform(3.0, 12.0, 200))  # 2 T_c = 10 s: about 78 % meet the distance criterion
    table = [_row(s) for s in settle] + [_row(None)] * 5 + [_row(None, completed=False)]
    intervals = envelope_intervals(table, Tc=5.0)
    k = sum(s <= 10.0 for s in settle)
    assert intervals["|p - p_h| <= 0.1 m for all t >= 2 T_c"] == wilson_interval(k, len(table))
    low, high = intervals["median distance settling time <= T_c"]
    values = np.sort(np.array(settle + [math.inf] * 6))
    j, kk = median_ranks(len(values))
    assert (low, high) == (values[j - 1], values[kk - 1])
    assert low <= np.median(values) <= high
    text = envelope_markdown(judge_envelope(table, 5.0), [], len(table), 5.0, intervals=intervals)
    assert "95 % interval" in text and f"{100 * low:.1f}" not in text  # the median's ends are in seconds
    assert f"{low:.3g} – {high:.3g}" in text


@pytest.mark.parametrize("n", [100, 200, 500, 1000, 1500, 5000])
def test_pt_study_names_the_fewest_settled_draws_that_confirm_99_percent(n):
    """Wilson's lower end reaches p0 exactly where the score statistic at p0 does:
    k/n - p0 >= z sqrt(p0 (1 - p0) / n), so the fewest k is the ceiling of that bound (None beyond n)."""
    from auv_mujoco.cli.commands.pt_study import _confirmation, fewest_to_confirm

    bound = n * (0.99 + Z95 * math.sqrt(0.99 * 0.01 / n))
    expected = math.ceil(bound - 1e-9) if bound <= n else None
    assert fewest_to_confirm(n) == expected
    text = _confirmation(n)
    assert (f"at least {expected} of them settle" in text) if expected else ("only on more draws" in text)
