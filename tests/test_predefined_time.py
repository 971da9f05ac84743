"""The predefined-time term k(x) (Lemma 2, NOTES 2-3, 6).

Property: x' = -k(x) reaches x = 0 within T_c from any x(0).  The settling
time from x0 is T(x0) = integral_0^|x0| dx / k(x) (k is odd and positive for
x > 0), computed here by adaptive quadrature after the substitution x = y^a
that removes the integrable singularity of 1/k at 0, and cross-checked by
solve_ivp with an event.  Lemma 2 (with NOTES' corrected gain) gives
T(x0) < T_c and T(x0) -> T_c as x0 -> infinity, so the bound is also
checked to be tight (a gain much larger than the paper's would pass the
first check but not the second).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from auv_mujoco.controllers.predefined_time import PredefinedTimeTerm

# (theta, varphi, zeta, Tc): Table 3's values and others with 2 theta (1 - varphi) < 1
PARAMS = [(0.9, 0.65, 1.0, 5.0), (0.9, 0.65, 0.3, 2.0), (0.5, 0.2, 2.0, 1.0), (1.2, 0.8, 1.0, 10.0)]
X0 = np.logspace(-3, 3, 13)


def settling_time(k, x0):
    """integral_0^x0 dx / k(x) with x = y^(1/(1-p)), p the small-x exponent of k."""
    p = k.inner_exponent  # k(x) ~ c x^p near 0, 0 < p < 1
    a = 1.0 / (1.0 - p)

    def integrand(y):
        x = y**a
        return a * y ** (a - 1.0) / k(x) if x > 0 else a / k.gain / k.zeta ** (2 - k.varphi)

    y_end = x0 ** (1.0 / a)
    # split at the hump of k (|x| ~ 1) so quad resolves both regimes
    pts = [v for v in (1e-2, 1.0, 10.0) if v < y_end]
    value, err = quad(integrand, 0.0, y_end, points=pts or None, limit=200, epsabs=1e-13, epsrel=1e-11)
    return value


@pytest.mark.parametrize("theta,varphi,zeta,Tc", PARAMS)
def test_settling_within_predefined_time(theta, varphi, zeta, Tc):
    k = PredefinedTimeTerm(theta, varphi, zeta, Tc)
    times = np.array([settling_time(k, x0) for x0 in X0])
    # quadrature error ~1e-11 relative; the bound is strict in Lemma 2, so no slack beyond that
    assert np.all(times <= Tc * (1 + 1e-9)), times
    assert np.all(np.diff(times) > 0)  # larger x0 takes longer
    # tight: from x0 = 1e3 the time is already most of T_c (Lemma 2's bound is the x0 -> inf limit)
    assert times[-1] > 0.5 * Tc


@pytest.mark.parametrize("theta,varphi,zeta,Tc", PARAMS[:2])
@pytest.mark.parametrize("x0", [1e-3, 1.0, 1e3, -1e3])
def test_settling_by_ode_integration(theta, varphi, zeta, Tc, x0):
    # A second method: DOP853 (rtol 1e-10) with an event at |x| = 1e-9 |x0|.  The time to that level
    # is T(x0) - T(level) by the quadrature (the tail T(level) ~ level^(1-p) / ((1-p) c) is not
    # negligible: p ~ 0.37, so it is ~1e-4 s from 1e-6); agreement within 1e-6 T_c.
    k = PredefinedTimeTerm(theta, varphi, zeta, Tc)
    level = 1e-9 * abs(x0)

    def event(t, x):
        return abs(x[0]) - level

    event.terminal = True
    sol = solve_ivp(
        lambda t, x: [-k(x[0])],
        (0.0, 2 * Tc),
        [x0],
        method="DOP853",
        events=event,
        rtol=1e-10,
        atol=1e-14 * abs(x0),
        max_step=Tc / 50,
    )
    assert sol.status == 1, "did not reach |x| = 1e-9 |x0| within 2 T_c"
    t_hit = sol.t_events[0][0]
    assert t_hit <= Tc
    expected = settling_time(k, abs(x0)) - settling_time(k, level)
    assert math.isclose(t_hit, expected, rel_tol=0, abs_tol=1e-6 * Tc)


def test_k_is_odd_and_matches_lyapunov_rate():
    # x k(x) = -V' with V = x^2/2: V' = -V^(th vp - th + 1) (V^th + zeta)^(2 - vp) / (th zeta (1-vp) T_c)
    # (predefined_time.py docstring / NOTES 2), written here from that formula.
    th, vp, ze, Tc = 0.9, 0.65, 1.0, 5.0
    k = PredefinedTimeTerm(th, vp, ze, Tc)
    xs = np.concatenate([-np.logspace(-4, 3, 30), np.logspace(-4, 3, 30)])
    for x in xs:
        V = 0.5 * x * x
        vdot = -(V ** (th * vp - th + 1)) * (V**th + ze) ** (2 - vp) / (th * ze * (1 - vp) * Tc)
        assert math.isclose(-x * k(x), vdot, rel_tol=1e-12)
        assert k(-x) == -k(x)
    assert k(0.0) == 0.0
