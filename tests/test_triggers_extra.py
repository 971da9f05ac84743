"""The baseline triggers: fixed threshold, relative threshold, Girard's dynamic threshold.

Driven with synthetic command sequences (no plant), checked against closed
forms (inter-event times of a ramp), their defining invariants, and a second
implementation (relative threshold = the paper's trigger with d_mu = 0).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import brentq

from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.base.params import from_table
from auv_mujoco.controllers.base import ControlOutput
from auv_mujoco.controllers.triggers import (
    DynamicRelativeThresholdParams,
    DynamicRelativeThresholdTrigger,
    DynamicThresholdParams,
    DynamicThresholdTrigger,
    FixedThresholdParams,
    FixedThresholdTrigger,
    RelativeThresholdParams,
    RelativeThresholdTrigger,
)

DT = 0.001
SCENARIO = SimpleNamespace(simulation=SimpleNamespace(dt=DT))


def out(tau, ve=(0.0, 0.0, 0.0)):
    return ControlOutput(tuple(tau), tuple(ve), (), (0.0, 0.0, 0.0))


def drive(trigger, taus, ves=None):
    """Feed sequences (N x 3); return held (N x 3), fired (N x 3), internal (N x 3)."""
    held, fired, internal = [], [], []
    for k, tau in enumerate(taus):
        ve = (0.0, 0.0, 0.0) if ves is None else ves[k]
        h, f, i = trigger.update(k, k * DT, out(tau, ve))
        held.append(h)
        fired.append(f)
        internal.append(i)
    return np.array(held, float), np.array(fired, bool), np.array(internal, float)


def ramp(rate, n):
    t = np.arange(n) * DT
    return np.stack([rate[0] * t, rate[1] * t, rate[2] * t], axis=1)


def random_walk(n, seed, scale=(5.0, 8.0, 8.0)):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(size=(n, 3)) * np.array(scale) * math.sqrt(DT) * 30, axis=0)


# --------------------------------------------------------------------------- fixed threshold
def test_fixed_threshold_on_a_ramp_fires_every_m_over_rate():
    m = (2.5, 10.5, 4.0)
    rate = (110.0, 310.0, 7.0)  # units per second; m / (rate dt) not an integer
    p = FixedThresholdParams(m=m, m_bar=(0.0, 0.0, 0.0))
    held, fired, _ = drive(FixedThresholdTrigger(p, SCENARIO), ramp(rate, 4000))
    for i in range(3):
        k = np.nonzero(fired[:, i])[0]
        # the error after an event at k0 is rate dt (k - k0): it first reaches m after
        # ceil(m / (rate dt)) samples (22.7, 33.9, 571.4: far from round-off at an integer)
        gap = math.ceil(m[i] / (rate[i] * DT))
        assert k[0] == 0
        assert np.all(np.diff(k) == gap), (i, np.unique(np.diff(k)))


@pytest.mark.parametrize("seed", [0, 1])
def test_fixed_threshold_invariant(seed):
    p = FixedThresholdParams()
    taus = random_walk(3000, seed)
    ves = np.random.default_rng(seed + 10).normal(size=(3000, 3))
    trig = FixedThresholdTrigger(p, SCENARIO)
    held, fired, internal = drive(trig, taus, ves)
    w = np.array([[trig.command(i, out(taus[k], ves[k])) for i in range(3)] for k in range(3000)])
    err_before = np.abs(w[1:] - held[:-1])
    # an event fires exactly when the error reaches m (the rule, re-evaluated here)
    np.testing.assert_array_equal(fired[1:], err_before >= np.array(p.m))
    # and between events the held value is within m of the command
    assert np.all(np.abs(w - held)[~fired] < np.array(p.m)[np.nonzero(~fired)[1]])
    np.testing.assert_array_equal(held[fired], w[fired])


def test_fixed_threshold_robust_term_limit():
    p = FixedThresholdParams()
    trig = FixedThresholdTrigger(p, SCENARIO)
    for ve in (50.0, -50.0):
        w = [trig.command(i, out((7.0, 7.0, 7.0), (ve,) * 3)) for i in range(3)]
        for i in range(3):
            # tau - mbar x / sqrt(x^2 + eps^2), x = ve mbar: off the sign limit by
            # mbar (1 - 1/sqrt(1 + (eps/x)^2)) <= mbar eps^2 / (2 x^2)
            x = ve * p.m_bar[i]
            tol = p.m_bar[i] * p.epsilon[i] ** 2 / (2 * x * x)
            assert abs(w[i] - (7.0 - math.copysign(p.m_bar[i], ve))) <= tol


def test_fixed_threshold_parameter_check():
    with pytest.raises(ScenarioError, match="m_bar"):
        from_table(FixedThresholdParams, {"m": [2.5, 10.5, 10.5], "m_bar": [2.0, 20.5, 20.5]}, "trigger")
    # 0 (send tau itself) is allowed
    from_table(FixedThresholdParams, {"m_bar": [0.0, 0.0, 0.0]}, "trigger")


# --------------------------------------------------------------------------- relative threshold
def test_relative_threshold_is_the_paper_trigger_with_constant_mu():
    n = 3000
    taus = random_walk(n, 3, scale=(40.0, 60.0, 60.0))
    ves = np.random.default_rng(4).normal(size=(n, 3)) * 0.5
    rel = RelativeThresholdTrigger(RelativeThresholdParams(mu=(0.02, 0.05, 0.1)), SCENARIO)
    paper = DynamicRelativeThresholdTrigger(
        DynamicRelativeThresholdParams(mu0=(0.02, 0.05, 0.1), d_mu=(0.0, 0.0, 0.0)), SCENARIO
    )
    a = drive(rel, taus, ves)
    b = drive(paper, taus, ves)
    # the same arithmetic: identical events and held values
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert a[1].sum() > 10  # the comparison is not vacuous


def test_paper_mu_solves_its_ode():
    trig = DynamicRelativeThresholdTrigger(DynamicRelativeThresholdParams(d_mu=(1.0, 5.0, 20.0)), SCENARIO)
    for t in (0.0, 3.0, 30.0):
        h = 1e-5
        mu = np.array(trig.mu(t))
        rate = (np.array(trig.mu(t + h)) - np.array(trig.mu(t - h) if t > 0 else trig.mu(t))) / (2 * h if t > 0 else h)
        # (51) mu' = -d_mu mu^2; central difference error O(h^2), forward O(h)
        np.testing.assert_allclose(rate, -np.array((1.0, 5.0, 20.0)) * mu**2, rtol=1e-3)


# --------------------------------------------------------------------------- Girard dynamic threshold
def test_dynamic_threshold_invariants():
    p = DynamicThresholdParams(lam=2.0, theta=0.5)
    n = 4000
    taus = random_walk(n, 5)
    ves = np.random.default_rng(6).normal(size=(n, 3))
    trig = DynamicThresholdTrigger(p, SCENARIO)
    held, fired, eta = drive(trig, taus, ves)
    w = np.array([[trig.command(i, out(taus[k], ves[k])) for i in range(3)] for k in range(n)])
    m = np.array(p.m)
    # eta >= 0 (Girard's eta never leaves [0, inf); the Euler step is clamped)
    assert np.all(eta >= 0.0)
    # eta' <= -lam eta + m, so eta <= max(eta0, m / lam)
    assert np.all(eta <= np.maximum(p.eta0, m / p.lam) + 1e-12)
    # the rule: fire iff |w - held| >= m + eta / theta, with eta as logged at that sample
    e = np.abs(w[1:] - held[:-1])
    np.testing.assert_array_equal(fired[1:], eta[1:] + p.theta * (m - e) <= 0.0)
    # so it never fires below the static threshold m
    assert np.all(e[fired[1:]] >= m[np.nonzero(fired[1:])[1]])


def test_dynamic_threshold_ramp_matches_the_continuous_time_solution():
    m, lam, theta, rate = 2.5, 1.0, 1.0, 1.0  # a slow ramp: the internal variable matters
    p = DynamicThresholdParams(m=(m, m, m), m_bar=(0.0, 0.0, 0.0), lam=lam, theta=theta)
    _, fired, _ = drive(DynamicThresholdTrigger(p, SCENARIO), ramp((rate,) * 3, 8000))
    k = np.nonzero(fired[:, 0])[0]
    # After an event with eta = 0 (the first one), e(s) = rate s and
    # eta(s) = (m/lam + rate/lam^2)(1 - exp(-lam s)) - rate s / lam; the next
    # event is the root of eta(s) + theta (m - rate s) = 0.
    g = lambda s: (m / lam + rate / lam**2) * (1 - math.exp(-lam * s)) - rate * s / lam + theta * (m - rate * s)
    s1 = brentq(g, m / rate, 100.0)
    assert s1 > m / rate  # later than the fixed threshold's m / rate = 2.5 s
    # forward Euler on eta and sampling: within a few samples of the exact time
    assert (k[1] - k[0]) * DT == pytest.approx(s1, abs=5 * DT)
    # fewer events than the fixed threshold on the same signal
    _, fired_fixed, _ = drive(
        FixedThresholdTrigger(FixedThresholdParams(m=(m,) * 3, m_bar=(0.0,) * 3), SCENARIO), ramp((rate,) * 3, 8000)
    )
    assert fired[:, 0].sum() < fired_fixed[:, 0].sum()
