"""A trajectory-level lower bound on the envelope mean |rho - R_h| in still water (issue 29) of the relaxed vehicle
of ``remus_capture_bound.py``, by dynamic programming over the whole run: one path per start, not one path
per instant.

``remus_capture_bound.py`` bounds |rho - R_h| pointwise in time: at every instant the least over all paths, a
different one for each instant. Here the same relaxed vehicle (horizontal curvature <= 1 / r_min, r_min the
steady full-rudder radius at the band's top speed divided by the open-loop transient overshoot, both measured
on the plant; speed in a band; along-track and depth left out) has to fly ONE path, and the least of its
whole cost

    J(x0) = min over paths of  integral_0^S |rho(s) - R_h| ds,    rho' = sin(gamma),
            gamma' = cos(gamma) / rho - kappa,  |kappa| <= 1 / r_min

(s: arc length; gamma: the angle from the course to the circle's tangent, positive out of the turn; kappa:
the path's curvature, positive into the turn; a straight path from the tangent drifts out, gamma' > 0) is
bounded from below by a backward dynamic programme on a grid of cells in (e = rho - R_h, gamma), gamma over
the whole circle. **Speed bands**: in time, the cost is integral |e| dt = integral |e| / v ds >= (1 / v_hi)
integral_0^{S} |e| ds with S >= v_lo T the path's length, and |e| >= 0, so the run's mean is at least
J(x0; S = v_lo T) / (v_hi T): for a constant speed (v_lo = v_hi = V) exactly the run's mean in arc length.

Whether this vehicle is more capable than REMUS is the relaxation's premise, not a theorem: in the
controller's own runs REMUS's path bends up to ~1.5 times tighter than its steady full-rudder turn while its
sideslip builds up (``--measured`` prints it; docs/remus100.md), so this bounds the relaxed vehicle only.

**Why the DP is a lower bound** (a conservative abstraction on a staggered grid). The arc length is cut into
steps of D; the state is e at a step s_n and the course gamma_m at its middle s_n + D / 2. For a cell of such
states every set below contains everything reachable from ANY point of the cell, whatever kappa(s) does
(measurable, not piecewise constant), with rho's and gamma's own bounds over the step:

* e_{n+1} - e_n = integral over the step of sin(gamma) in [Delta_min, Delta_max]: gamma(s) lies within
  |s - D / 2| times the rate bounds of gamma_m (it reached gamma_m and goes on from it; w = gamma' bounded over
  every rho within D of the cell and every gamma within reach, |gamma'| <= 1 / r_min + 1 / rho_min); where sin
  is monotone over that hull the extreme courses' integrals bound it (Taylor with the remainder |sin''| <= 1
  taken off: rigorous, no cancellation), elsewhere D times sin's extremes over the hull;
* the next middle course in gamma_m + D [w_min, w_max] (rates with rho within D / 2 of e_{n+1}'s cell);
* the step's cost integral |e| >= |integral e| = |D e_n + integral_0^D (D - s) sin(gamma(s)) ds|, the least
  over the cell the same way (0 where the bounds of integral e straddle 0).

Every cell met by one of those intervals is a successor (a point on an edge counts for both cells), so by
induction from V_N = 0 a cell's value V_n <= the cost-to-go of every path from every point of it: V_n(cell) =
C(cell) + min over e_{n+1}'s cells of min over the next course's cells of V_{n+1}. From a start point the
first half step's courses are taken from the point itself. A path may leave the e-grid (|e| >= E): its
cost-to-go is then at least integral_0^H max(0, E - s) ds (|rho'| <= 1), which is what such a successor is
worth. gamma wraps round (no escape in gamma). The bound is loose by what the cells forget each step (a
cell's width of e and of gamma: the abstract vehicle may turn ~h_gamma / D faster and close ~h_e / D faster
than the real one) and by the staggering (the radial move knows the course at the step's middle only: ~ D /
(4 r_min) of course): both fall with the grid, so the finer grid gives the better bound.

**How tight** (upper estimates of the relaxed optimum, feasible paths of the same relaxed vehicle): the DP's
own policy rolled out on the exact kinematics (kappa from 41 levels and 1 / R_h, the one whose step cost plus
next value is least), then refined by scipy's L-BFGS-B over a piecewise-constant kappa(s) (a smoothed |e| as
objective; the path's cost integrated on exact arcs). The relaxed optimum lies between the bound and that.
In a band with v_lo < v_hi both estimate J(v_lo T) / (v_hi T), the same relaxation as the bound.

**REMUS's own** radial part: the controller's runs of ``remus_targets.py`` (still water, same starts), their
mean |rho - R_h| over the run, the path's largest curvature and its speeds (``--measured``, both plants or
``--plants ode``; ``--bands none`` for that alone).

    nice -n 10 .venv/bin/python benchmarks/remus_trajectory_bound.py [--starts 100] [--he 0.0025]
        [--hgamma 0.00025] [--step 0.5] [--bands 0,1,2,3] [--direct 100] [--measured] [--save FILE.npz]
"""

from __future__ import annotations

import argparse
import math
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numba as nb
import numpy as np

# benchmarks/ is on sys.path when this runs as a script (and the tests put it there)
import remus_capture_bound as cb
from remus_targets import DRAWS
from remus_turn_limit import steady_turn

from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import montecarlo as mc

EPS = 1e-9  # widening of every interval before it is mapped to cells (a point on an edge belongs to both)
TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------------------------------------------------
# the grid: piecewise uniform in e (fine about the circle, coarse beyond) and in gamma (fine about the tangent)


@dataclass(frozen=True)
class Grid:
    """Cells [lo[i], hi[i]) in e = rho - R_h (m) and in gamma (rad, periodic on [-pi, pi)); each axis three
    uniform pieces (coarse, fine, coarse), given by their starts, widths and counts."""

    e_starts: np.ndarray
    e_widths: np.ndarray
    e_counts: np.ndarray
    g_starts: np.ndarray
    g_widths: np.ndarray
    g_counts: np.ndarray

    @property
    def ne(self):
        return int(self.e_counts.sum())

    @property
    def ng(self):
        return int(self.g_counts.sum())

    def e_edges(self):
        return _edges(self.e_starts, self.e_widths, self.e_counts)

    def g_edges(self):
        return _edges(self.g_starts, self.g_widths, self.g_counts)


def _edges(starts, widths, counts):
    lo = np.concatenate([s + w * np.arange(n) for s, w, n in zip(starts, widths, counts)])
    hi = np.concatenate([s + w * np.arange(1, n + 1) for s, w, n in zip(starts, widths, counts)])
    return lo, hi


def _pieces(lo, fine_lo, fine_hi, hi, h_fine, h_coarse):
    """Three uniform pieces [lo, fine_lo), [fine_lo, fine_hi), [fine_hi, hi) (the coarse ones rounded out to
    whole cells of about h_coarse, the fine one to whole cells of h_fine)."""
    nf = int(math.ceil((fine_hi - fine_lo) / h_fine - 1e-9))
    fine_hi = fine_lo + nf * h_fine
    n0 = max(1, int(math.ceil((fine_lo - lo) / h_coarse)))
    n2 = max(1, int(math.ceil((hi - fine_hi) / h_coarse)))
    return (
        np.array([fine_lo - n0 * h_coarse, fine_lo, fine_hi]),
        np.array([h_coarse, h_fine, h_coarse]),
        np.array([n0, nf, n2], dtype=np.int64),
    )


def make_grid(h_e=0.002, h_gamma=5e-4, e_fine=(-2.5, 5.0), e_range=(-12.0, 15.0), gamma_fine=0.6, h_coarse=0.02):
    """The grid of the bound: e fine (h_e) on e_fine, coarse (h_coarse) out to e_range; gamma fine (h_gamma) on
    |gamma| <= gamma_fine, coarse (about h_coarse) round the rest of the circle."""
    es, ew, en = _pieces(e_range[0], e_fine[0], e_fine[1], e_range[1], h_e, h_coarse)
    nf = int(math.ceil(2 * gamma_fine / h_gamma))
    gf = nf * h_gamma / 2
    nc = max(1, int(math.ceil((math.pi - gf) / h_coarse)))
    hc = (math.pi - gf) / nc  # the coarse pieces close the circle exactly
    gs = np.array([-math.pi, -gf, gf])
    gw = np.array([hc, h_gamma, hc])
    gn = np.array([nc, nf, nc], dtype=np.int64)
    return Grid(es, ew, en, gs, gw, gn)


@nb.njit(cache=True)
def _cell(x, starts, widths, counts):
    """The cell holding x on a three-piece axis: -1 below it, the cell count above it."""
    if x < starts[0]:
        return -1
    first = 0
    for p in range(3):
        end = starts[p] + widths[p] * counts[p]
        if x < end or p == 2:
            j = int(math.floor((x - starts[p]) / widths[p]))
            if j < 0:
                j = 0
            if j >= counts[p]:
                if p == 2:
                    return first + counts[p]
                j = counts[p] - 1
            return first + j
        first += counts[p]
    return first


@nb.njit(cache=True)
def _gcell(x, starts, widths, counts, ng):
    """The unwrapped index of the gamma cell holding x (cell index + ng * number of turns)."""
    turns = math.floor((x + math.pi) / TWO_PI)
    y = x - turns * TWO_PI
    j = _cell(y, starts, widths, counts)
    if j >= ng:  # rounding at +pi
        j = ng - 1
    if j < 0:
        j = 0
    return j + int(turns) * ng


# ---------------------------------------------------------------------------------------------------------
# rigorous bounds of the step's integrals


@nb.njit(cache=True)
def _sin_range(lo, hi):
    """(min, max) of sin over [lo, hi]."""
    if hi - lo >= TWO_PI:
        return -1.0, 1.0
    a, b = math.sin(lo), math.sin(hi)
    smin, smax = min(a, b), max(a, b)
    # a maximum pi/2 + 2 pi n or a minimum -pi/2 + 2 pi n inside
    if math.floor((hi - math.pi / 2) / TWO_PI) > math.floor((lo - math.pi / 2) / TWO_PI):
        smax = 1.0
    if math.floor((hi + math.pi / 2) / TWO_PI) > math.floor((lo + math.pi / 2) / TWO_PI):
        smin = -1.0
    return smin, smax


@nb.njit(cache=True)
def _cos_range(lo, hi):
    return _sin_range(lo + math.pi / 2, hi + math.pi / 2)


@nb.njit(cache=True)
def _sin_monotone(lo, hi):
    """+1 if sin rises over all of [lo, hi], -1 if it falls over all of it, 0 otherwise."""
    n = math.floor((lo + math.pi / 2) / math.pi)  # lo in [-pi/2 + n pi, pi/2 + n pi)
    if hi <= -math.pi / 2 + (n + 1) * math.pi:
        return 1 if n % 2 == 0 else -1
    return 0


@nb.njit(cache=True)
def _rate_bounds(g_lo, g_hi, rho_lo, rho_hi, kappa_max):
    """Bounds (w_min, w_max) of gamma' = cos(gamma) / rho - kappa over gamma in [g_lo, g_hi], rho in
    [rho_lo, rho_hi] (> 0), |kappa| <= kappa_max."""
    cmin, cmax = _cos_range(g_lo, g_hi)
    c_hi = cmax / rho_lo if cmax >= 0.0 else cmax / rho_hi
    c_lo = cmin / rho_hi if cmin >= 0.0 else cmin / rho_lo
    return c_lo - kappa_max, c_hi + kappa_max


@nb.njit(cache=True)
def _int_poly_sin(x0, m, length, p, q, upper):
    """A bound of integral_0^L (p + q u) sin(x0 + m u) du (p + q u >= 0 on [0, L]): below (upper False) or
    above, from sin(x0 + y) = sin x0 + y cos x0 - y^2 sin(xi) / 2 with |sin(xi)| <= 1 (no cancellation)."""
    l2, l3 = length * length, length**3
    core = math.sin(x0) * (p * length + q * l2 / 2.0) + m * math.cos(x0) * (p * l2 / 2.0 + q * l3 / 3.0)
    rem = m * m / 2.0 * (p * l3 / 3.0 + q * length**4 / 4.0)
    return core + rem if upper else core - rem


@nb.njit(cache=True)
def _half_window(x_lo, x_hi, e_a, e_b, radius, kappa_max, h, gs, gw, gn, ng):
    """Unwrapped gamma cells reachable in arc length h from a course in [x_lo, x_hi] and e in [e_a, e_b]."""
    r_lo, r_hi = radius + e_a - h, radius + e_b + h
    wabs = kappa_max + 1.0 / r_lo
    w0, w1 = _rate_bounds(x_lo - h * wabs, x_hi + h * wabs, r_lo, r_hi, kappa_max)
    return _gcell(x_lo + h * w0 - EPS, gs, gw, gn, ng), _gcell(x_hi + h * w1 + EPS, gs, gw, gn, ng)


@nb.njit(cache=True, parallel=True)
def transitions(e_lo, e_hi, g_lo, g_hi, es, ew, en, gs, gw, gn, radius, kappa_max, d):
    """The abstraction on the staggered grid: e at the steps s_n, the course gamma_m at their middles
    s_n + D / 2. Per cell (i, g) (e_n in cell i, gamma_m in cell g): the window of e_{n+1} (cell offsets; past
    the grid: -1 - i or ne - i), the step's least cost, and the window of the next middle course (a whole step
    on from gamma_m, with e_{n+1} in cell i: unwrapped cell offsets). See the module docstring for why each
    contains every path."""
    ne, ng = e_lo.size, g_lo.size
    g_win = np.empty((ne, ng, 2), np.int32)
    e_win = np.empty((ne, ng, 2), np.int32)
    cost = np.empty((ne, ng))
    h = d / 2.0
    for i in nb.prange(ne):
        a, b = e_lo[i], e_hi[i]
        for g in range(ng):
            alpha, beta = g_lo[g], g_hi[g]
            # the next middle course: from gamma_m a whole step, rho within D / 2 of e_{n+1}'s cell i
            lo, hi = _half_window(alpha, beta, a, b, radius, kappa_max, d, gs, gw, gn, ng)
            g_win[i, g, 0], g_win[i, g, 1] = lo - g, hi - g
            # the step [s_n, s_n + D] about its middle: rho within D of the cell, gamma(s) within
            # |s - D / 2| |gamma'|max of gamma_m; before the middle gamma(s) in gamma_m - (D/2 - s) [w0, w1],
            # after it gamma_m + (s - D/2) [w0, w1]
            r_lo, r_hi = radius + a - d, radius + b + d
            wabs = kappa_max + 1.0 / r_lo
            hull_lo, hull_hi = alpha - h * wabs, beta + h * wabs
            w0, w1 = _rate_bounds(hull_lo, hull_hi, r_lo, r_hi, kappa_max)
            mono = _sin_monotone(hull_lo, hull_hi)
            if mono != 0:
                # the least sin path: the lower course (sin rising) or the upper one (sin falling), each half
                x_lo, x_hi = (alpha, beta) if mono == 1 else (beta, alpha)
                m_before, m_after = (-w1, w0) if mono == 1 else (-w0, w1)
                n_before, n_after = (-w0, w1) if mono == 1 else (-w1, w0)
                # e_{n+1} - e_n = integral_0^D sin(gamma)
                dmin = _int_poly_sin(x_lo, m_before, h, 1.0, 0.0, False) + _int_poly_sin(
                    x_lo, m_after, h, 1.0, 0.0, False
                )
                dmax = _int_poly_sin(x_hi, n_before, h, 1.0, 0.0, True) + _int_poly_sin(
                    x_hi, n_after, h, 1.0, 0.0, True
                )
                # integral_0^D (D - s) sin(gamma(s)) ds: weight D/2 + u before the middle, D/2 - u after it
                wmin = _int_poly_sin(x_lo, m_before, h, h, 1.0, False) + _int_poly_sin(x_lo, m_after, h, h, -1.0, False)
                wmax = _int_poly_sin(x_hi, n_before, h, h, 1.0, True) + _int_poly_sin(x_hi, n_after, h, h, -1.0, True)
            else:
                smin, smax = _sin_range(hull_lo, hull_hi)
                dmin, dmax = d * smin, d * smax
                wmin, wmax = d * d / 2.0 * smin, d * d / 2.0 * smax
            e_win[i, g, 0] = _cell(a + dmin - EPS, es, ew, en) - i
            e_win[i, g, 1] = _cell(b + dmax + EPS, es, ew, en) - i
            # the step's cost: integral_0^D |e| >= |integral_0^D e| = |D e_n + integral_0^D (D - s) sin(gamma)|
            cost[i, g] = max(0.0, d * a + wmin, -(d * b + wmax))
    return g_win, e_win, cost


# ---------------------------------------------------------------------------------------------------------
# the backward recursion


@nb.njit(cache=True, parallel=True)
def _gamma_stage(v, g_win, out):
    """out[i, g] = min of v[i, g'] over the (periodic) window g + g_win[i, g] (a sparse table per row)."""
    ne, ng = v.shape
    off_lo = g_win[:, :, 0].min()
    off_hi = g_win[:, :, 1].max()
    span = off_hi - off_lo + 1
    levels = 1
    while (1 << levels) <= span:
        levels += 1
    width = ng + span
    for i in nb.prange(ne):
        table = np.empty((levels, width))
        for j in range(width):
            table[0, j] = v[i, (j + off_lo) % ng]
        for lev in range(1, levels):
            half = 1 << (lev - 1)
            for j in range(width - (1 << lev) + 1):
                x, y = table[lev - 1, j], table[lev - 1, j + half]
                table[lev, j] = x if x < y else y
        for g in range(ng):
            lo = g + g_win[i, g, 0] - off_lo
            n = g_win[i, g, 1] - g_win[i, g, 0] + 1
            lev = 0
            while (2 << lev) <= n:
                lev += 1
            x, y = table[lev, lo], table[lev, lo + n - (1 << lev)]
            out[i, g] = x if x < y else y


@nb.njit(cache=True, parallel=True)
def _e_stage(u, e_win, below, above, out):
    """out[i, g] = min of u[i', g] over i' in i + e_win[i, g]; a window past the grid's end is worth ``below``
    or ``above`` there (the escape's bound)."""
    ne, ng = u.shape
    for i in nb.prange(ne):
        for g in range(ng):
            lo = i + e_win[i, g, 0]
            hi = i + e_win[i, g, 1]
            best = math.inf
            if lo < 0:
                best = below
                lo = 0
            if hi >= ne:
                best = min(best, above)
                hi = ne - 1
            for k in range(lo, hi + 1):
                if u[k, g] < best:
                    best = u[k, g]
            out[i, g] = best


def escape_value(edge, remaining):
    """integral_0^H max(0, E - s) ds: the least cost-to-go of a path at distance E from the circle (|rho'| <= 1)."""
    e, hor = abs(edge), max(remaining, 0.0)
    return e * e / 2.0 if hor >= e else hor * (e - hor / 2.0)


@dataclass
class Solution:
    """The DP's values at the read steps (remaining arc length -> values on the grid, float32) and its set-up."""

    grid: Grid
    radius: float
    r_min: float
    step: float
    values: dict
    seconds: float


def solve(grid, radius, r_min, horizon, step, keep=(), progress=False):
    """The backward DP over ``horizon`` m of arc length in steps of ``step``; returns the value grids (on the
    staggered grid: e at a step, the course at its middle) at the remaining horizons in ``keep`` (m, multiples
    of the step) and at the whole horizon."""
    t0 = time.process_time()
    e_lo, e_hi = grid.e_edges()
    g_lo, g_hi = grid.g_edges()
    g_win, e_win, cost = transitions(
        e_lo, e_hi, g_lo, g_hi, *_axes(grid), float(radius), 1.0 / float(r_min), float(step)
    )
    n_steps = int(round(horizon / step))
    keep_steps = {int(round(k / step)) for k in keep} | {n_steps}
    v = np.zeros((grid.ne, grid.ng))  # past the horizon: nothing more to pay
    u = np.empty_like(v)
    values = {}
    for m in range(1, n_steps + 1):  # m: the steps left from s_n, after this one m - 1
        rem_next = (m - 1) * step
        _gamma_stage(v, g_win, u)  # over the next middle course, given e_{n+1}'s cell
        _e_stage(u, e_win, escape_value(e_lo[0], rem_next), escape_value(e_hi[-1], rem_next), v)
        v += cost
        if m in keep_steps:
            values[round(m * step, 9)] = v.astype(np.float32)
        if progress and m % 20 == 0:
            print(f"  step {m}/{n_steps}, {time.process_time() - t0:.0f} s CPU", flush=True)
    return Solution(grid, float(radius), float(r_min), float(step), values, time.process_time() - t0)


def _axes(grid):
    return grid.e_starts, grid.e_widths, grid.e_counts, grid.g_starts, grid.g_widths, grid.g_counts


@nb.njit(cache=True)
def _point_value(v, e0, gamma0, radius, kappa_max, h, es, ew, en, gs, gw, gn):
    """min of the staggered values v[cell(e0), gamma_m] over the middle courses reachable from the point
    (e0, gamma0) in half a step: the bound on the cost-to-go from that point (inf off the grid)."""
    ne, ng = v.shape
    i = _cell(e0, es, ew, en)
    if i < 0 or i >= ne:
        return math.inf
    lo, hi = _half_window(gamma0, gamma0, e0, e0, radius, kappa_max, h, gs, gw, gn, ng)
    best = math.inf
    for g in range(lo, hi + 1):
        x = v[i, g % ng]
        if x < best:
            best = x
    return best


def value_at(sol, remaining, e0, gamma0):
    """The DP's bound on integral_0^remaining |e| ds over every path from (e0, gamma0)."""
    v = sol.values[round(remaining, 9)]
    x = _point_value(v, float(e0), float(gamma0), sol.radius, 1.0 / sol.r_min, sol.step / 2.0, *_axes(sol.grid))
    if not math.isfinite(x):
        raise ValueError(f"e0 = {e0} m is outside the grid")
    return float(x)


# ---------------------------------------------------------------------------------------------------------
# feasible paths of the relaxed vehicle: exact arcs about the centre at the origin


@nb.njit(cache=True)
def path_cost(x, y, chi, radius, kappa, seg, sub, smooth):
    """integral |rho - R| ds (or of sqrt(e^2 + smooth^2) if smooth > 0) of the path with curvature kappa[j] on
    segment j (length seg), from (x, y, chi) about the origin: exact arcs, the integral by the trapezoid rule on
    ``sub`` pieces a segment. Returns (cost, x, y, chi) at the end."""
    total = 0.0
    ds = seg / sub
    e = math.hypot(x, y) - radius
    f0 = math.sqrt(e * e + smooth * smooth) if smooth > 0 else abs(e)
    for j in range(kappa.size):
        k = kappa[j]
        for _ in range(sub):
            if abs(k) > 1e-12:
                nchi = chi + k * ds
                x += (math.sin(nchi) - math.sin(chi)) / k
                y -= (math.cos(nchi) - math.cos(chi)) / k
                chi = nchi
            else:
                x += ds * math.cos(chi)
                y += ds * math.sin(chi)
            e = math.hypot(x, y) - radius
            f1 = math.sqrt(e * e + smooth * smooth) if smooth > 0 else abs(e)
            total += 0.5 * (f0 + f1) * ds
            f0 = f1
    return total, x, y, chi


def polar(x, y, chi, radius):
    """(e, gamma) of a pose (x, y, course chi) about the origin: gamma = phi + pi/2 - chi, the angle from the
    pose's course to the counter-clockwise tangent, so that rho' = sin(gamma) and gamma' = cos(gamma) / rho -
    kappa with kappa = chi' (positive: into a counter-clockwise turn)."""
    e = math.hypot(x, y) - radius
    gamma = math.remainder(math.atan2(y, x) + math.pi / 2 - chi, TWO_PI)
    return e, gamma


def pose(e, gamma, radius, phi=0.0):
    """A pose (x, y, chi) at (e, gamma) and polar angle phi (the inverse of ``polar``)."""
    rho = radius + e
    return rho * math.cos(phi), rho * math.sin(phi), phi + math.pi / 2 - gamma


def rollout(sol, e0, gamma0, horizon, levels=41):
    """kappa per step of the DP's policy from (e0, gamma0): of ``levels`` curvatures in [-1/r_min, 1/r_min]
    (and 1 / R), the one whose step cost plus the next cell's value (the kept grid nearest the remaining
    horizon) is least. Returns (kappa per step, the path's cost)."""
    grid, step, radius = sol.grid, sol.step, sol.radius
    kmax = 1.0 / sol.r_min
    cand = np.unique(np.concatenate([np.linspace(-kmax, kmax, levels), [1.0 / radius]]))
    cand = cand[np.abs(cand) <= kmax + 1e-15]
    kept = np.array(sorted(sol.values))
    x, y, chi = pose(e0, gamma0, radius)
    n = int(round(horizon / step))
    kappas = np.empty(n)
    one = np.empty(1)
    for m in range(n, 0, -1):
        rem = (m - 1) * step
        key = kept[np.argmin(np.abs(kept - rem))] if rem > 0 else None
        best, best_k = math.inf, 0.0
        for k in cand:
            one[0] = k
            c, nx, ny, nchi = path_cost(x, y, chi, radius, one, step, 5, 0.0)
            if key is not None:
                e1, g1 = polar(nx, ny, nchi, radius)
                c += min(1e9, _point_value(sol.values[key], e1, g1, radius, kmax, step / 2.0, *_axes(grid)))
            if c < best:
                best, best_k = c, k
        kappas[n - m] = best_k
        one[0] = best_k
        _, x, y, chi = path_cost(x, y, chi, radius, one, step, 5, 0.0)
    cost = path_cost(*pose(e0, gamma0, radius), radius, kappas, step, 10, 0.0)[0]
    return kappas, cost


def direct(e0, gamma0, radius, r_min, horizon, kappa0=None, seg=0.5, free=60.0, smooth=0.01, maxiter=300):
    """A direct trajectory optimisation of the same relaxed problem: kappa piecewise constant on segments of
    ``seg`` m, |kappa| <= 1 / r_min; the first ``free`` m optimised by scipy's L-BFGS-B (bounds, numeric
    gradient) on the smoothed cost of the whole path, the rest held at ``kappa0`` (resampled; the circle's
    curvature without it), from which it starts. Returns (kappa per segment, the exact cost of the better of
    the start and the result)."""
    from scipy.optimize import minimize

    n = int(round(horizon / seg))
    n_free = min(n, int(round(free / seg)))
    kmax = np.full(n, 1.0 / r_min)
    if kappa0 is None:
        full = np.full(n, 1.0 / radius)
    else:
        src = np.asarray(kappa0, float)
        full = src[np.minimum(((np.arange(n) + 0.5) * seg / (horizon / src.size)).astype(int), src.size - 1)]
    full = np.clip(full, -kmax, kmax)
    start = pose(e0, gamma0, radius)
    sub = max(1, int(round(seg / 0.1)))

    def whole(head):
        k = full.copy()
        k[:n_free] = head
        return k

    def objective(head):
        return path_cost(*start, radius, whole(head), seg, sub, smooth)[0]

    bounds = [(-k, k) for k in kmax[:n_free]]
    res = minimize(objective, full[:n_free], method="L-BFGS-B", bounds=bounds, options={"maxiter": maxiter})
    found = whole(np.clip(res.x, -kmax[:n_free], kmax[:n_free]))
    c_found = path_cost(*start, radius, found, seg, sub, 0.0)[0]
    c_start = path_cost(*start, radius, full, seg, sub, 0.0)[0]
    return (found, c_found) if c_found <= c_start else (full, c_start)


# ---------------------------------------------------------------------------------------------------------
# the starts, REMUS's measured radial part, and the table


def envelope_starts(sc, n, seed):
    """(e0, gamma0) of the envelope's starts about the helix's circle (montecarlo's draws, ``DRAWS``), and
    their poses (as ``remus_capture_bound`` takes them: the course is the yaw)."""
    centre, radius, _ = cb.helix_circle(sc)
    runs = mc.draw_runs(sc, n, DRAWS, seed)
    starts = []
    for j in range(runs.n):
        eta = runs.eta0[j]
        e0, gamma0 = polar(eta[0] - centre[0], eta[1] - centre[1], eta[4], radius)
        # the helix turns clockwise in (x, y): its tangent is gamma = pi. The relaxed problem is symmetric under
        # a reflection (gamma -> pi - gamma, kappa -> -kappa, the same bounds), so the start is taken mirrored,
        # its course measured from the tangent it travels along (positive: out of the turn)
        if math.cos(gamma0) < 0.0:
            gamma0 = math.remainder(math.pi - gamma0, TWO_PI)
        starts.append((e0, gamma0))
    return np.array(starts), runs, centre, radius


def _measured_one(job):
    source, plant, k, seed = job
    from auv_mujoco.engine.simulation import simulate

    sc = load_scenario(source, [("current.speed", 0.0), ("plant.name", plant)])
    runs = mc.draw_runs(sc, 1, DRAWS, seed, start=k)
    res = simulate(runs.member_scenario(sc, 0))
    centre, radius, _ = cb.helix_circle(sc)
    eta = res["eta"]
    radial = np.abs(np.hypot(eta[:, 0] - centre[0], eta[:, 1] - centre[1]) - radius)
    dist = np.linalg.norm(eta[:, :3] - res["reference"], axis=1)
    # the path's horizontal curvature and speed (from the positions), after the first second
    t = res.time
    vx, vy = np.gradient(eta[:, 0], t), np.gradient(eta[:, 1], t)
    ax, ay = np.gradient(vx, t), np.gradient(vy, t)
    speed = np.hypot(vx, vy)
    kappa = np.abs(vx * ay - vy * ax) / np.maximum(speed, 1e-6) ** 3
    late = t >= 1.0
    return (
        bool(res.summary()["completed"]),
        float(radial.mean()),
        float(dist.mean()),
        float(kappa[late].max()),
        float(speed[late].min()),
        float(speed[late].max()),
    )


def measured(source, plant, n, seed, workers):
    """Per start (completed, mean |rho - R_h|, mean distance) of the controller's still-water runs."""
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(_measured_one, [(source, plant, k, seed) for k in range(n)]))


def pointwise_radial(sc, runs, centre, radius, r_min, v_lo, v_hi):
    """Per start the pointwise bound's radial part (remus_capture_bound's b_r, its run mean)."""
    duration = sc.simulation.duration
    t = np.arange(1, int(round(duration / cb.DT)) + 1) * cb.DT
    out = []
    for j in range(runs.n):
        eta = runs.eta0[j]
        gap = cb.radial_gap(eta[:2], eta[4], centre, radius, r_min, v_hi * duration)
        out.append(float(cb.radial_bound_in_time(gap, t, v_lo, v_hi, cb.DT).mean()))
    return np.array(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="remus100-tracking")
    ap.add_argument("--plant", default="ode", choices=("ode", "mujoco"), help="the plant of the turn measurement")
    ap.add_argument("--starts", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--he", type=float, default=0.0025, help="m: the fine cells' width in e")
    ap.add_argument("--hgamma", type=float, default=2.5e-4, help="rad: the fine cells' width in gamma")
    ap.add_argument("--step", type=float, default=0.5, help="m: the DP's arc-length step")
    ap.add_argument("--bands", default="0,1,2,3", help="indices of remus_capture_bound.BANDS to bound ('none': no DP)")
    ap.add_argument("--direct", type=int, default=100, help="starts refined by the direct optimisation")
    ap.add_argument("--measured", action="store_true", help="also REMUS's own radial part (remus_targets' runs)")
    ap.add_argument("--plants", default="ode,mujoco", help="the plants of --measured")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--save", default=None, help="an .npz file for the per-start numbers")
    args = ap.parse_args()

    sc = load_scenario(args.scenario)
    duration = sc.simulation.duration
    starts, runs, centre, radius = envelope_starts(sc, args.starts, args.seed)
    grid = make_grid(args.he, args.hgamma)
    saved = {"e0": starts[:, 0], "gamma0": starts[:, 1]}
    print(
        f"{args.scenario}: circle R_h = {radius:.2f} m, {duration:g} s; envelope {DRAWS}, seed {args.seed}, "
        f"{runs.n} starts; grid {grid.ne} x {grid.ng} cells (fine: h_e {args.he} m, h_gamma {args.hgamma} rad), "
        f"step {args.step} m"
    )
    if args.measured:
        for plant in args.plants.split(","):
            t0 = time.time()
            rows = measured(args.scenario, plant, runs.n, args.seed, args.workers)
            ok = [r for r in rows if r[0]]
            saved[f"measured_radial_{plant}"] = np.array([r[1] for r in rows])
            saved[f"measured_distance_{plant}"] = np.array([r[2] for r in rows])
            kap = np.array([r[3] for r in rows])
            saved[f"measured_max_curvature_{plant}"] = kap
            print(
                f"REMUS, {plant}: the path's curvature at most {kap.max():.4f} 1/m (median of the starts' "
                f"largest {np.median(kap):.4f}); its speed in [{min(r[4] for r in rows):.3f}, "
                f"{max(r[5] for r in rows):.3f}] m/s after the first second",
                flush=True,
            )
            print(
                f"REMUS, {plant}, still water: {len(ok)}/{len(rows)} runs completed; mean |rho - R_h| "
                f"{np.mean([r[1] for r in ok]):.4f} m, mean distance to p_h {np.mean([r[2] for r in ok]):.4f} m "
                f"({time.time() - t0:.0f} s wall)",
                flush=True,
            )
    bands = [] if args.bands == "none" else [int(x) for x in args.bands.split(",")]
    if bands:
        print(
            "| speeds (m/s) | radius used (m) | starts | pointwise bound, radial part (m) "
            "| trajectory bound, DP (m) | max of the two per start (m) | DP policy's path (m) "
            "| best path found (m) | DP CPU time (s) |"
        )
        print("|---|---|---|---|---|---|---|---|---|")
    solved = {}
    for b in bands:
        v_lo, v_hi, rpm = cb.BANDS[b]
        _, _, steady = steady_turn(args.scenario, args.plant, rpm)
        ratio = max(1.0, cb.transient_curvature_ratio(args.scenario, args.plant, rpm))
        r_min = steady / ratio
        horizon = v_lo * duration
        if rpm not in solved:  # one DP per radius, over the longest horizon of its bands
            horizons = sorted({c[0] * duration for c in cb.BANDS if c[2] == rpm})
            keep = set(horizons) | {float(x) for x in np.arange(20.0, horizons[-1], 20.0)}  # the policy's
            solved[rpm] = solve(grid, radius, r_min, horizons[-1], args.step, keep=sorted(keep))
        sol = solved[rpm]
        scale = 1.0 / (v_hi * duration)
        dp = np.array([value_at(sol, horizon, e, g) for e, g in starts]) * scale
        point = pointwise_radial(sc, runs, centre, radius, r_min, v_lo, v_hi)
        policy, best = np.empty(runs.n), np.empty(runs.n)
        for j, (e, g) in enumerate(starts):
            kap, c = rollout(sol, e, g, horizon)
            policy[j] = c * scale
            best[j] = (
                min(c, direct(e, g, radius, r_min, horizon, kappa0=kap)[1]) * scale if j < args.direct else c * scale
            )
        if np.any(dp > best + 1e-9):
            raise SystemExit(f"band {v_lo}-{v_hi}: the DP bound exceeds a feasible path's cost on a start")
        for name, arr in (("pointwise", point), ("dp", dp), ("policy", policy), ("best", best)):
            saved[f"{name}_{v_lo:g}-{v_hi:g}"] = arr
        print(
            f"| {v_lo:g}-{v_hi:g} | {r_min:.2f} | {runs.n} | {point.mean():.4f} | {dp.mean():.4f} "
            f"| {np.maximum(dp, point).mean():.4f} | {policy.mean():.4f} | {best.mean():.4f} | {sol.seconds:.0f} |",
            flush=True,
        )
        below = dp < point - 1e-12
        print(
            f"    DP below the pointwise bound on {int(below.sum())} of {runs.n} starts, by at most "
            f"{max(0.0, float(np.max(point - dp))):.4f} m",
            flush=True,
        )
    if args.save:
        np.savez(args.save, **saved)


if __name__ == "__main__":
    main()
