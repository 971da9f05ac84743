"""benchmarks/remus_capture_bound.py: the radial bound is a bound (no curvature-limited path comes closer) and
it holds the drift a yaw error out of the turn forces (small-angle geometry)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
cb = pytest.importorskip("remus_capture_bound")

CENTRE = np.array([0.0, -30.0])
RADIUS = 30.0
R_MIN = 20.0
S_MAX = 40.0


def start(offset, course):
    """A point ``offset`` m outside the circle at its top (0, 0) + offset, course ``course`` rad from the tangent
    (north; positive: to starboard, out of the port turn)."""
    return np.array([0.0, offset]), course


def random_closest(p0, chi0, n, seed):
    """|rho - R| along n random paths of curvature in {-1, 0, 1} / R_MIN (switched every 0.5 m), integrated
    here with exact arcs, independently of the script's extremals."""
    rng = np.random.default_rng(seed)
    m = int(S_MAX / cb.DS) + 1
    out = np.empty((n, m))
    for k in range(n):
        kappa = np.repeat(rng.integers(-1, 2, size=m // 50 + 1), 50)[:m] / R_MIN
        chi = chi0 + np.concatenate([[0.0], np.cumsum(kappa[:-1] * cb.DS)])
        step_x = np.where(
            kappa[:-1] != 0,
            (np.sin(chi[1:]) - np.sin(chi[:-1])) / np.where(kappa[:-1] != 0, kappa[:-1], 1),
            np.cos(chi[:-1]) * cb.DS,
        )
        step_y = np.where(
            kappa[:-1] != 0,
            -(np.cos(chi[1:]) - np.cos(chi[:-1])) / np.where(kappa[:-1] != 0, kappa[:-1], 1),
            np.sin(chi[:-1]) * cb.DS,
        )
        x = p0[0] + np.concatenate([[0.0], np.cumsum(step_x)])
        y = p0[1] + np.concatenate([[0.0], np.cumsum(step_y)])
        out[k] = np.abs(np.hypot(x - CENTRE[0], y - CENTRE[1]) - RADIUS)
    return out


@pytest.mark.parametrize("offset, course", [(-0.5, 0.25), (0.5, -0.2), (0.8, 0.2), (0.0, 0.0)])
def test_no_path_comes_closer_than_the_bound(offset, course):
    p0, chi0 = start(offset, course)
    gap = cb.radial_gap(p0, chi0, CENTRE, RADIUS, R_MIN, S_MAX)
    dist = random_closest(p0, chi0, 150, seed=3)
    assert np.all(dist >= gap[None, : dist.shape[1]] - 1e-9)


def test_on_the_circle_along_it_the_bound_is_zero():
    p0, chi0 = start(0.0, 0.0)
    assert np.all(cb.radial_gap(p0, chi0, CENTRE, RADIUS, R_MIN, S_MAX) == 0.0)


def test_the_drift_out_of_the_turn_is_the_polar_geometry():
    # on the circle, course gamma0 out of the turn, turning in at full curvature: in polar form
    # rho' = sin(gamma), gamma' = -1 / R_MIN + cos(gamma) / rho (arc length s), integrated here by scipy;
    # the least-rho path must drift out until gamma = 0 (about gamma0^2 / (2 (1 / R_MIN - 1 / RADIUS)) = 1.2 m)
    from scipy.integrate import solve_ivp

    gamma0 = 0.2
    p0, chi0 = start(0.0, gamma0)
    gap = cb.radial_gap(p0, chi0, CENTRE, RADIUS, R_MIN, S_MAX)
    sol = solve_ivp(
        lambda s, y: [math.sin(y[1]), -1 / R_MIN + math.cos(y[1]) / y[0]],
        (0.0, S_MAX),
        [RADIUS, gamma0],
        method="DOP853",
        rtol=1e-9,
        atol=1e-9,
        dense_output=True,
        events=lambda s, y: y[1],
    )
    s_turned = float(sol.t_events[0][0])
    drift = float(sol.sol(s_turned)[0]) - RADIUS
    assert 1.0 < drift < 1.2
    assert gap.max() == pytest.approx(drift - cb.DS, abs=1e-3)  # the script's bound is the drift less DS
    assert np.argmax(gap) * cb.DS == pytest.approx(s_turned, abs=2 * cb.DS)


def test_the_window_minimum():
    values = np.random.default_rng(0).random(1000)
    lo = np.array([0, 5, 17, 999, 300])
    hi = np.array([0, 9, 600, 999, 301])
    expect = [values[a : b + 1].min() for a, b in zip(lo, hi)]
    assert np.array_equal(cb.window_min(values, lo, hi), expect)


def test_the_speed_band_keeps_the_least_gap_within_reach():
    gap = np.array([3.0, 2.0, 0.0, 1.0, 4.0, 5.0] + [6.0] * 10)
    t = np.array([1.0, 2.0, 3.0]) * cb.DS  # arc lengths v t in units of DS
    assert math.isclose(cb.radial_bound_in_time(gap, t, 1.0, 1.0)[0], 2.0)
    assert math.isclose(cb.radial_bound_in_time(gap, t, 2.0, 2.0)[1], 4.0)  # s = 4 DS exactly
    assert math.isclose(cb.radial_bound_in_time(gap, t, 1.0, 2.0)[1], 0.0)  # s in [2, 4] DS reaches the 0
