"""benchmarks/remus_trajectory_bound.py: the DP's abstraction holds every path (one step, checked against an
independent integration), its bound meets closed forms, no feasible path (random bang-bang ones, the direct
optimisation, the DP's own policy) costs less, and it is not below the pointwise bound where that is tight.

A coarse grid throughout (cells of 1 cm x 4 mrad about the circle, 3 cm x 30 mrad beyond): the bound is looser
there, still a bound."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
tb = pytest.importorskip("remus_trajectory_bound")
cb = pytest.importorskip("remus_capture_bound")

RADIUS = 30.0
R_MIN = 20.0
STEP = 1.0
HORIZON = 40.0
GRID = tb.make_grid(h_e=0.01, h_gamma=0.004, e_range=(-6.0, 8.0), gamma_fine=0.5, h_coarse=0.03)


@pytest.fixture(scope="module")
def solution():
    return tb.solve(GRID, RADIUS, R_MIN, HORIZON, STEP)


def arcs(e0, gamma0, kappa, ds):
    """(x, y, chi) along the path of curvature kappa[j] on piece j (length ds), from (e0, gamma0) at polar
    angle 0 about the origin: exact arcs, written here independently of the script's path_cost."""
    rho = RADIUS + e0
    x, y, chi = [rho], [0.0], [math.pi / 2 - gamma0]  # gamma: from the course to the counter-clockwise tangent
    for k in kappa:
        c = chi[-1]
        if abs(k) > 1e-12:
            x.append(x[-1] + (math.sin(c + k * ds) - math.sin(c)) / k)
            y.append(y[-1] - (math.cos(c + k * ds) - math.cos(c)) / k)
        else:
            x.append(x[-1] + ds * math.cos(c))
            y.append(y[-1] + ds * math.sin(c))
        chi.append(c + k * ds)
    return np.array(x), np.array(y), np.array(chi)


def radial_cost(x, y, ds):
    """integral |rho - R| ds by the trapezoid rule (the pieces are short: its error is below 1e-4 here)."""
    e = np.abs(np.hypot(x, y) - RADIUS)
    return float(np.sum(0.5 * (e[1:] + e[:-1])) * ds)


# --------------------------------------------------------------------------------------------------------
# the abstraction


def test_the_step_integral_bounds_bracket_the_integral():
    from scipy.integrate import quad

    rng = np.random.default_rng(0)
    for _ in range(100):
        x0, m, length = rng.uniform(-3, 3), rng.uniform(-0.2, 0.2), rng.uniform(0.05, 1.0)
        p, q = rng.uniform(0, 1), rng.choice([-1.0, 0.0, 1.0])
        p = max(p, -q * length)  # the weight p + q u stays >= 0 on [0, L]
        exact = quad(lambda u: (p + q * u) * math.sin(x0 + m * u), 0.0, length)[0]
        assert tb._int_poly_sin(x0, m, length, p, q, False) <= exact + 1e-12
        assert tb._int_poly_sin(x0, m, length, p, q, True) >= exact - 1e-12


def test_sin_ranges():
    xs = np.linspace(-7, 7, 15)
    for lo in xs:
        for width in (0.01, 0.5, 2.0, 4.0):
            grid = np.sin(np.linspace(lo, lo + width, 2001))
            smin, smax = tb._sin_range(lo, lo + width)
            assert smin <= grid.min() + 1e-12 and smax >= grid.max() - 1e-12
            assert smin == pytest.approx(grid.min(), abs=1e-5) and smax == pytest.approx(grid.max(), abs=1e-5)
            mono = tb._sin_monotone(lo, lo + width)
            steps = np.diff(grid)
            if mono == 1:
                assert np.all(steps >= -1e-15)
            elif mono == -1:
                assert np.all(steps <= 1e-15)


def test_one_step_of_any_path_stays_in_the_windows():
    # random starts and random curvature histories (20 pieces a step, levels anywhere in the bounds or at
    # them), integrated here on exact arcs over a step and a half: e at s = D and the course at s = 3 D / 2
    # lie in the cells the abstraction allows from the cells of e at s = 0 and of the course at s = D / 2,
    # and the step's cost is at least its bound
    e_lo, e_hi = GRID.e_edges()
    g_lo, g_hi = GRID.g_edges()
    axes = (GRID.e_starts, GRID.e_widths, GRID.e_counts, GRID.g_starts, GRID.g_widths, GRID.g_counts)
    g_win, e_win, cost = tb.transitions(e_lo, e_hi, g_lo, g_hi, *axes, RADIUS, 1.0 / R_MIN, STEP)
    rng = np.random.default_rng(1)
    ng, pieces = GRID.ng, 20
    ds = STEP / pieces
    for _ in range(1500):
        e0 = rng.uniform(-2.0, 3.0)
        g0 = rng.uniform(-math.pi, math.pi) if rng.random() < 0.3 else rng.uniform(-0.5, 0.5)
        kappa = rng.uniform(-1, 1, 3 * pieces // 2) / R_MIN
        bang = rng.random(kappa.size) < 0.5
        kappa[bang] = np.sign(kappa[bang]) / R_MIN
        x, y, chi = arcs(e0, g0, kappa, ds)
        mid, end = pieces // 2, pieces
        i = tb._cell(math.hypot(x[0], y[0]) - RADIUS, GRID.e_starts, GRID.e_widths, GRID.e_counts)
        g_mid = tb.polar(x[mid], y[mid], chi[mid], RADIUS)[1]
        g = tb._gcell(g_mid, GRID.g_starts, GRID.g_widths, GRID.g_counts, ng) % ng
        i1 = tb._cell(math.hypot(x[end], y[end]) - RADIUS, GRID.e_starts, GRID.e_widths, GRID.e_counts)
        assert e_win[i, g, 0] <= i1 - i <= e_win[i, g, 1]
        g_next = tb.polar(x[-1], y[-1], chi[-1], RADIUS)[1]
        cell_next = tb._gcell(g_next, GRID.g_starts, GRID.g_widths, GRID.g_counts, ng)
        lo, hi = g + g_win[i1, g, 0], g + g_win[i1, g, 1]
        assert any(lo <= cell_next + turn * ng <= hi for turn in (-1, 0, 1))
        assert radial_cost(x[: end + 1], y[: end + 1], ds) >= cost[i, g] - 1e-4


# --------------------------------------------------------------------------------------------------------
# closed forms


def test_on_the_circle_along_it_the_bound_is_zero(solution):
    assert tb.value_at(solution, HORIZON, 0.0, 0.0) == 0.0
    assert tb.value_at(solution, HORIZON, 0.0, math.pi) == 0.0  # along it the other way round


@pytest.mark.parametrize("e0, gamma0", [(1.0, -math.pi / 2), (0.5, math.pi / 2)])
def test_a_radial_line_without_turning(e0, gamma0):
    # with (almost) no curvature a start on the radial line stays on it: e(s) = e0 + s sin(gamma0), whose
    # cost over H is e0^2 / 2 + (H - e0)^2 / 2 inward and e0 H + H^2 / 2 outward. The DP's tolerance: per
    # step a cell's width of e (0.01 m) and of course (0.03 rad in the coarse cells there), over 3 steps
    horizon = 3.0
    sol = tb.solve(GRID, RADIUS, 1e9, horizon, STEP)
    exact = e0**2 / 2 + (horizon - e0) ** 2 / 2 if gamma0 < 0 else e0 * horizon + horizon**2 / 2
    bound = tb.value_at(sol, horizon, e0, gamma0)
    assert bound <= exact + 1e-12
    assert bound >= exact - 3 * (0.01 + 0.03) * horizon


# --------------------------------------------------------------------------------------------------------
# no feasible path does better


STARTS = [(0.0, 0.2), (1.0, 0.3), (-1.0, 0.3), (0.8, 0.0), (-0.5, -0.25), (0.3, math.pi - 0.2)]


@pytest.mark.parametrize("e0, gamma0", STARTS)
def test_no_random_path_costs_less_than_the_bound(solution, e0, gamma0):
    bound = tb.value_at(solution, HORIZON, e0, gamma0)
    rng = np.random.default_rng(2)
    ds = 0.05
    for _ in range(60):
        kappa = np.repeat(rng.integers(-1, 2, size=int(HORIZON / 0.5)), 10) / R_MIN  # switched every 0.5 m
        x, y, _ = arcs(e0, gamma0, kappa, ds)
        assert radial_cost(x, y, ds) >= bound


@pytest.mark.parametrize("e0, gamma0", STARTS[:3])
def test_the_policy_and_the_direct_optimisation_cost_more(solution, e0, gamma0):
    bound = tb.value_at(solution, HORIZON, e0, gamma0)
    kappa, policy = tb.rollout(solution, e0, gamma0, HORIZON)
    assert np.all(np.abs(kappa) <= 1 / R_MIN + 1e-12)
    k_direct, direct = tb.direct(e0, gamma0, RADIUS, R_MIN, HORIZON, kappa0=kappa, seg=2.0, maxiter=60)
    x, y, _ = arcs(e0, gamma0, np.repeat(k_direct, 40), 0.05)  # the direct path, integrated here
    assert radial_cost(x, y, 0.05) == pytest.approx(direct, rel=1e-3)
    assert bound <= direct <= policy + 1e-9
    # the relaxed optimum lies in [bound, direct]: the coarse grid's bound is within a factor of 3 of it
    assert direct <= 3.0 * bound + 0.5


def test_the_pointwise_bound_is_nearly_the_best_path_so_the_dp_is_not_above_it(solution):
    # Why the DP does not beat the pointwise bound: from these starts the pointwise bound is already within a
    # few per cent of a feasible path's cost (the least-rho extremal is nearly the best path itself), and the
    # DP's cells lose more than that. Both stay below every feasible path.
    centre = np.array([0.0, 0.0])
    for e0, gamma0 in ((0.0, 0.25), (-0.5, 0.3)):
        x, y, chi = tb.pose(e0, gamma0, RADIUS)
        gap = cb.radial_gap(np.array([x, y]), chi, centre, RADIUS, R_MIN, HORIZON)
        pointwise = float(np.sum(np.minimum(gap[1:], gap[:-1])) * cb.DS)  # the gap's least over each step
        bound = tb.value_at(solution, HORIZON, e0, gamma0)
        kappa, policy = tb.rollout(solution, e0, gamma0, HORIZON)
        best = min(policy, tb.direct(e0, gamma0, RADIUS, R_MIN, HORIZON, kappa0=kappa, seg=2.0, maxiter=60)[1])
        assert pointwise <= best and bound <= best
        assert pointwise >= 0.9 * best
