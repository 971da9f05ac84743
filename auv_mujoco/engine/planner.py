"""The capture's planner (issue 28): the earliest arrival on p_h, by a compiled Gauss-Newton solver.

``reachability.ReachProblem.earliest`` finds the earliest horizon T that a
piecewise-constant command reaches with ``scipy.optimize.least_squares``:
tens of solves, each run to scipy's tolerances, with Python between every
evaluation.  That costs about 1.6 s per start, 4 s per captured run with the
re-solves.  This module solves the same problem (the same residuals and the
same Jacobian: :func:`reachability.arrival_residuals`,
:func:`reachability.arrival_jacobian`, so a plan is accepted by
``ReachProblem``'s own check) in compiled code:

* **one solve** is a bounded Levenberg-Marquardt iteration in its
  minimum-norm form.  The arrival has 13 residuals (15 with the LOS rows) and 3 x ``knots``
  commands, so the step dx = -J^T (J J^T + lambda I)^-1 r needs a 15 x 15
  Cholesky, not a 36 x 36 one; a command at its bound whose descent points
  outward is frozen for the step, and the step is clipped into [-1, 1]
  (the actuator limits).  It stops as soon as every arrival residual is
  within ``target`` of its tolerance (0.8: the prototype's arrival box) and
  no path limit's peak exceeds its own, not at a least-squares optimum:
  that is what makes a solve take a few iterations rather than 80
  evaluations;
* **the earliest horizon** starts at ``first_horizon`` (the capture's
  max_horizon, 6 s) or the latest arrival the capture allows (min(max_horizon,
  T_c)), whichever is longer, from zero torque, then from ``restarts`` random
  commands (a fixed seed: the same plan on every executor), and where none
  reaches it, the same on longer horizons (``horizon_growth``: 1.5 and 2 times
  it, as reach's 6, 9, 12 s); a longer horizon is easier to reach from zero
  torque (at T_c = 2 s, starting at 2 s left 22 of 40 pt-study draws without a
  plan, starting at 6 s 13; on the envelope, 52 of 60 starts are reached from
  6 s alone, 59 with 9 and 12 s too).  It shortens a
  reached horizon by steps that grow by half after each reached one and
  halve after each miss, warm-started from the last reached commands (the
  knots are fractions of the horizon, so they carry over), down to a step
  of ``resolution``.  Where it ends by the latest arrival, a second chain
  (``second``, the capture's ``second_chain``: 1.1) starts from zero torque
  on 1.1 times that arrival, with a budget of its own, and the earlier of the
  two is kept: where a shortening ends depends on the path its first horizon
  set (on the envelope's first 100 starts, a first horizon of 3.5 to 8 s
  instead of 6 s moved the arrival by -0.25 to +0.3 s, p10 to p90).  On 100
  envelope starts of another seed (7) it moved the median arrival from 2.64 to
  2.54 s on MuJoCo's hull and from 2.62 to 2.55 s on Eq. (5), for about 0.07 s
  of CPU.  Where the search ends beyond the latest arrival, the search
  is made once more from 1.25 times it (``retry``), and where that fails too,
  at the latest arrival itself from structured guesses (``surge_switches``:
  zero torque, then bang-bang surge commands that back off first or go first,
  each switching at a share of the horizon), with a budget of its own.  A
  start ahead of p_h must back off before it can meet it, which a plan
  shortened from 6 s never does: at T_c = 2 s this stage plans 32 of the 35
  of the pt-study's first 200 draws the earlier stages left without a plan.
  Where that fails as well, once more at the latest arrival from dive guesses
  (``dive_guesses``, :func:`dive_guesses`): a start well above p_h must pitch
  nose-down, dive and pitch back, which none of the earlier guesses does (at
  T_c = 2 s every start of the pt-study's 1000 draws the earlier stages leave
  without a plan starts 1.6-2.5 m above p_h(0); this stage plans 10 of the 24).
  A plan not shortened to the latest arrival is none.

There is no wall clock in compiled code, and a time limit would make a plan
depend on the machine's load; the solver's watchdog is a budget of
residual evaluations per plan (``budget``), which bounds its time and keeps
the plan the same on every executor.  A plan past the budget is the last
reached one (or none).

Why not CasADi's IPOPT as the planner (the issue's prototype: 0.165 s median
per first plan, 40 intervals, direct multiple shooting)?  Measured in this
project (``ipopt_planner.py``, the same problem, knots and RK4 substeps, and
``benchmarks/bench_capture.py --pt 200``, CPU time): its first plan takes
0.45 s median, 0.88 s p90 and 1.9 s max on the pt-study's engaged draws at
T_c = 2 s, three times this solver's 0.14 s; casadi is 277 MB and would
become a runtime dependency of the default.  But this solver is local: before
its deadline guesses it found no plan by 2 s for 41 of those 200 draws, and IPOPT serves 35 of the
41 from one guess, all 41 with its second and third guesses.  So IPOPT stands behind it
where it fails (``[capture] planner = "compiled+ipopt"``, the ``[ipopt]``
extra; docs/diagnosis.md, mode 23), and this solver, which reuses the
compiled plant of ``reachability`` and adds no dependency, makes every plan
it can.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.jit import compiled
from ..core.reference import reference_sample
from .reachability import LOS, N_MINIMISED, N_RESIDUALS, PEAKS, arrival_jacobian, arrival_residuals

REACHED, NOT_REACHED, BUDGET = 0, 1, 2


@compiled
def plan_error(res, start_excess):
    """The largest scaled arrival residual of :func:`arrival_residuals`' ``res`` (the arrival, the LOS rows), the
    path limits' peaks counted from ``start_excess`` (3, scaled: what the start itself already exceeds them
    by, or zeros): ``ReachProblem.error``."""
    worst = 0.0
    for k in range(10):
        worst = max(worst, abs(res[k]))
    for k in range(LOS, PEAKS):
        worst = max(worst, abs(res[k]))
    for k in range(3):
        worst = max(worst, res[PEAKS + k] - start_excess[k])
    return worst


@compiled
def cholesky_solve(a, b, n):
    """The solution of a x = b for the symmetric positive definite n x n ``a`` (overwritten by its
    Cholesky factor); False if ``a`` is not positive definite."""
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        if not s > 0.0:
            return False
        a[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s / a[j, j]
    for i in range(n):  # forward: L y = b
        s = b[i]
        for k in range(i):
            s -= a[i, k] * b[k]
        b[i] = s / a[i, i]
    for i in range(n - 1, -1, -1):  # back: L^T x = y
        s = b[i]
        for k in range(i + 1, n):
            s -= a[k, i] * b[k]
        b[i] = s / a[i, i]
    return True


@compiled
def lm_solve(pp, s0, x, limits, horizon, substeps, m, d, G, goal, scale, path_limits, limit_tol, los, start_excess,
             target, max_iterations, counter):  # fmt: skip
    """One bounded minimum-norm Levenberg-Marquardt solve on ``horizon`` from the scaled commands ``x``
    (knots x 3 in [-1, 1], improved in place).  Returns the final :func:`plan_error`; stops where it is
    <= ``target``, after ``max_iterations`` Jacobians, or when ``counter[0]`` (residual evaluations, added
    to) reaches ``counter[1]`` (the plan's budget)."""
    n_vars = x.shape[0] * 3
    rows = N_MINIMISED
    res = np.empty(N_RESIDUALS)
    trial_res = np.empty(N_RESIDUALS)
    jac = np.empty((rows, n_vars))
    a = np.empty((rows, rows))
    jjt = np.empty((rows, rows))
    y = np.empty(rows)
    step = np.empty(x.shape)
    trial = np.empty(x.shape)
    free = np.empty(n_vars, dtype=np.bool_)
    arrival_residuals(pp, s0, x, limits, horizon, substeps, m, d, G, goal, scale, path_limits, limit_tol, los, res)
    counter[0] += 1
    err = plan_error(res, start_excess)
    cost = 0.0
    for k in range(rows):
        cost += res[k] * res[k]
    lam = -1.0
    for _ in range(max_iterations):
        if err <= target or counter[0] >= counter[1]:
            break
        arrival_jacobian(pp, s0, x, limits, horizon, substeps, m, d, G, goal, scale, path_limits, limit_tol, los, jac)
        counter[0] += 1 + x.shape[0] // 2  # a Jacobian costs about half a flight per command interval
        # a command at its bound whose descent (-J^T r) points outward stays there for this step
        for c in range(n_vars):
            g = 0.0
            for k in range(rows):
                g += jac[k, c] * res[k]
            v = x[c // 3, c % 3]
            free[c] = not ((v >= 1.0 and g < 0.0) or (v <= -1.0 and g > 0.0))
        jjt_trace = 0.0
        for i in range(rows):
            for j in range(i + 1):
                s = 0.0
                for c in range(n_vars):
                    if free[c]:
                        s += jac[i, c] * jac[j, c]
                jjt[i, j] = s
                jjt[j, i] = s
            jjt_trace += jjt[i, i]
        if lam < 0.0:
            lam = 1e-6 * jjt_trace / rows + 1e-12
        improved = False
        while not improved and counter[0] < counter[1] and lam < 1e12 * (jjt_trace + 1.0):
            # (J J^T + lambda I) y = r, on a copy of J J^T (the solve overwrites it)
            for i in range(rows):
                for j in range(rows):
                    a[i, j] = jjt[i, j]
                a[i, i] += lam
                y[i] = res[i]
            if not cholesky_solve(a, y, rows):
                lam *= 4.0
                continue
            for c in range(n_vars):
                s = 0.0
                if free[c]:
                    for k in range(rows):
                        s += jac[k, c] * y[k]
                step[c // 3, c % 3] = -s
            for i in range(x.shape[0]):
                for j in range(3):
                    trial[i, j] = min(1.0, max(-1.0, x[i, j] + step[i, j]))
            arrival_residuals(pp, s0, trial, limits, horizon, substeps, m, d, G, goal, scale, path_limits,
                              limit_tol, los, trial_res)  # fmt: skip
            counter[0] += 1
            trial_cost = 0.0
            for k in range(rows):
                trial_cost += trial_res[k] * trial_res[k]
            if trial_cost < cost:
                improved = True
                for i in range(x.shape[0]):
                    for j in range(3):
                        x[i, j] = trial[i, j]
                for k in range(N_RESIDUALS):
                    res[k] = trial_res[k]
                cost = trial_cost
                err = plan_error(res, start_excess)
                lam = max(lam / 3.0, 1e-12)
            else:
                lam *= 4.0
        if not improved:
            break
    return err


@compiled
def goal_at(rk, t, psi_origin, free_turns, out):
    """Into ``out``: ``ReachProblem._arguments``' goal at time ``t`` (p_h(t), p_h'(t), the tangent's pitch and
    yaw, the yaw's mode), from the compiled reference; the yaw on the branch nearest ``psi_origin`` unless
    ``free_turns``."""
    ref = reference_sample(rk, t)
    v = ref.dp
    theta_path = -math.atan2(v[2], math.hypot(v[0], v[1]))
    psi_path = math.atan2(v[1], v[0])
    if not free_turns:
        psi_path = psi_origin + (psi_path - psi_origin + math.pi) % (2.0 * math.pi) - math.pi
    for k in range(3):
        out[k] = ref.p[k]
        out[3 + k] = v[k]
        out[9 + k] = ref.ddp[k]
    out[6] = theta_path
    out[7] = psi_path
    out[8] = 1.0 if free_turns else 0.0


@compiled
def earliest_plan(pp, rk, start, s0, limits, latest, knots, substeps, m, d, G, psi_origin, free_turns, scale,
                  path_limits, limit_tol, los, start_excess, target, max_iterations, shorten_iterations, restarts, first_horizon, first_step,
                  resolution, seed, budget, out_x, horizon_growth, retry, guesses, dives, second):  # fmt: skip
    """The earliest horizon <= ``latest`` reached from ``s0`` at time ``start`` (module docstring), its scaled
    commands in ``out_x`` (knots x 3); returns (horizon, error, residual evaluations), horizon = inf where
    none is reached within the budget.  Where the search from ``first_horizon`` finds none by ``latest``, it
    is made once more from ``retry`` times ``latest`` (0: not), and where that finds none either, from
    ``latest`` itself, starting from each of ``guesses`` (n x knots x 3 scaled commands; n = 0: not) with a
    budget of its own, and where that finds none, the same from each of ``dives``; where the search from
    ``first_horizon`` finds one by ``latest``, a second chain from ``second`` times its arrival (0: none)."""
    counter = np.zeros(2, dtype=np.int64)
    counter[1] = budget
    np.random.seed(seed)
    first = max(latest, first_horizon)  # a longer horizon is easier from zero torque; shortened from there
    none = np.zeros((0, knots, 3))
    best_t, best_err = search_and_shorten(pp, rk, start, s0, limits, knots, substeps, m, d, G, psi_origin,
                                          free_turns, scale, path_limits, limit_tol, los, start_excess, target,
                                          max_iterations, shorten_iterations, restarts, first, first_step,
                                          resolution, counter, out_x, horizon_growth, none)  # fmt: skip
    if second > 0.0 and best_t <= latest:
        # a second chain, from zero torque on ``second`` times the first chain's arrival, with a budget of its
        # own: where a shortening ends depends on the path its first horizon set, and a fresh one from near the
        # arrival often ends earlier (never later: the earlier of the two is kept)
        used = counter[0]
        counter[0] = 0
        x2 = np.zeros((knots, 3))
        t2, e2 = search_and_shorten(pp, rk, start, s0, limits, knots, substeps, m, d, G, psi_origin, free_turns,
                                    scale, path_limits, limit_tol, los, start_excess, target, max_iterations,
                                    shorten_iterations, restarts, second * best_t, first_step, resolution, counter,
                                    x2, np.ones(1), none)  # fmt: skip
        counter[0] += used
        if t2 < best_t:
            best_t, best_err = t2, e2
            out_x[:, :] = x2
    if best_t > latest and retry > 0.0 and counter[0] < counter[1]:
        # a start the long first horizon leaves beyond the latest arrival: once more from just beyond it
        # (the shortening's warm start then stays close to the arrivals that matter)
        best_t, best_err = search_and_shorten(pp, rk, start, s0, limits, knots, substeps, m, d, G, psi_origin,
                                              free_turns, scale, path_limits, limit_tol, los, start_excess, target,
                                              max_iterations, shorten_iterations, restarts, retry * latest,
                                              first_step, resolution, counter, out_x, np.ones(1), none)  # fmt: skip
    used = counter[0]
    # the guess stages, each at the latest arrival itself with a budget of its own, only where every stage before
    # found nothing (so a start an earlier stage serves keeps its plan): first the surge guesses, for a start
    # ahead of p_h that must back off first, which no plan shortened from a longer horizon does; then the dive
    # guesses, for a start well above p_h that must pitch nose-down, dive and pitch back (or the mirror)
    for stage in (guesses, dives):
        if best_t <= latest:
            break
        if stage.shape[0] == 0:
            continue
        counter[0] = 0
        best_t, best_err = search_and_shorten(pp, rk, start, s0, limits, knots, substeps, m, d, G, psi_origin,
                                              free_turns, scale, path_limits, limit_tol, los, start_excess, target,
                                              max_iterations, shorten_iterations, restarts, latest, first_step,
                                              resolution, counter, out_x, np.ones(1), stage)  # fmt: skip
        used += counter[0]
    if best_t > latest:  # not shortened to the latest arrival: no plan
        return math.inf, best_err, used
    return best_t, best_err, used


@compiled
def search_and_shorten(pp, rk, start, s0, limits, knots, substeps, m, d, G, psi_origin, free_turns, scale,
                       path_limits, limit_tol, los, start_excess, target, max_iterations, shorten_iterations,
                       restarts, first, first_step, resolution, counter, out_x, horizon_growth, guesses):  # fmt: skip
    """:func:`earliest_plan`'s search from ``first`` (times each of ``horizon_growth``, until one is reached),
    each horizon from zero torque, then ``restarts`` random commands (or from each of ``guesses`` where there
    are any), then its shortening; returns (the shortest horizon reached (inf: none), its error), its commands
    in ``out_x``."""
    arrival_only = (0.0, los[1], los[2], los[3], los[4], los[5], los[6], los[7])
    x = np.zeros((knots, 3))
    goal = np.empty(12)
    best_t = math.inf
    best_err = math.inf
    attempts = restarts + 1 if guesses.shape[0] == 0 else guesses.shape[0]
    for growth in horizon_growth:
        horizon = first * growth
        for attempt in range(attempts):
            if guesses.shape[0] > 0:
                x[:, :] = guesses[attempt]
            elif attempt == 0:
                x[:, :] = 0.0
            else:
                for i in range(knots):
                    for j in range(3):
                        x[i, j] = np.random.uniform(-1.0, 1.0)
            goal_at(rk, start + horizon, psi_origin, free_turns, goal)
            if los[0] > 0.5:  # the arrival alone first: the LOS rows are steep far from it (atan of e_perp / L)
                lm_solve(pp, s0, x, limits, horizon, substeps, m, d, G, goal, scale, path_limits, limit_tol,
                         arrival_only, start_excess, target, max_iterations, counter)  # fmt: skip
            err = lm_solve(pp, s0, x, limits, horizon, substeps, m, d, G, goal, scale, path_limits, limit_tol,
                           los, start_excess, target, max_iterations, counter)  # fmt: skip
            if err <= target:
                best_t, best_err = horizon, err
                out_x[:, :] = x
                break
            if counter[0] >= counter[1]:
                break
        if math.isfinite(best_t) or counter[0] >= counter[1]:
            break
    if not math.isfinite(best_t):
        return best_t, best_err
    dt = first_step * best_t
    trial = np.empty((knots, 3))
    while dt >= resolution and counter[0] < counter[1]:
        horizon = best_t - dt
        if horizon <= resolution:
            dt *= 0.5
            continue
        trial[:, :] = out_x
        goal_at(rk, start + horizon, psi_origin, free_turns, goal)
        err = lm_solve(pp, s0, trial, limits, horizon, substeps, m, d, G, goal, scale, path_limits, limit_tol,
                       los, start_excess, target, shorten_iterations, counter)  # fmt: skip
        if err <= target:
            best_t, best_err = horizon, err
            out_x[:, :] = trial
            dt *= 1.5
        else:
            dt *= 0.5
    return best_t, best_err


@compiled
def fixed_plan(pp, rk, start, s0, x, limits, horizon, substeps, m, d, G, psi_origin, free_turns, scale,
               path_limits, limit_tol, los, start_excess, target, max_iterations, budget):  # fmt: skip
    """A re-solve on a fixed ``horizon`` from ``s0`` at time ``start``, warm-started from ``x`` (improved in
    place); returns (error, residual evaluations)."""
    counter = np.zeros(2, dtype=np.int64)
    counter[1] = budget
    goal = np.empty(12)
    goal_at(rk, start + horizon, psi_origin, free_turns, goal)
    err = lm_solve(pp, s0, x, limits, horizon, substeps, m, d, G, goal, scale, path_limits, limit_tol,
                   los, start_excess, target, max_iterations, counter)  # fmt: skip
    return err, counter[0]


def deadline_guesses(knots: int, switches) -> np.ndarray:
    """The first guesses tried at the latest arrival where the search finds no plan by it (``[capture]
    surge_switches``; none where empty): zero torque, then for each share s of ``switches`` the surge command
    at -1 up to s of the horizon and +1 after it (backing off first: a start ahead of p_h), then the same
    with +1 first; pitch and yaw at zero.  Scaled commands (knots x 3 in [-1, 1]), n x knots x 3."""
    if not len(switches):
        return np.zeros((0, knots, 3))
    guesses = [np.zeros((knots, 3))]
    for first in (-1.0, 1.0):
        for share in switches:
            x = np.zeros((knots, 3))
            k = int(round(share * knots))
            x[:k, 0], x[k:, 0] = first, -first
            guesses.append(x)
    return np.ascontiguousarray(guesses)


# The surge and pitch commands (scaled, 12 knots over the horizon) of the mean of CasADi's IPOPT plans
# (ipopt_planner.py, minimum time) for pt draws 0, 163, 298 and 333 at T_c = 2 s: starts 1.8-2.5 m above
# p_h that the compiled planner's earlier stages left without a plan; rounded, with surge's first knot at -1
# (mean -0.82) and pitch's seventh at 0 (mean -0.29, draw 0's -1 alone).  Surge: a short back-off, full ahead,
# easing, braking, a last push; pitch: nose-down, then back, then the level-off at the arrival.
_DIVE_SURGE = np.array([-1.0, 1.0, 1.0, 1.0, 1.0, 0.85, 0.6, 0.3, -1.0, -1.0, -0.35, 1.0])
_DIVE_PITCH = np.array([-1.0, -1.0, -0.45, 0.95, 0.9, 0.0, 0.0, 0.75, 0.95, 0.75, -0.65, -1.0])
# the same as bang-bang segments (end as a share of the horizon, value), which IPOPT's plans approach
_DIVE_SURGE_BANG = ((0.67, 1.0), (0.92, -1.0), (1.0, 1.0))
_DIVE_PITCH_BANG = ((0.25, -1.0), (0.42, 1.0), (0.58, 0.0), (0.83, 1.0), (1.0, -1.0))


def _segments(knots: int, pieces) -> np.ndarray:
    """A piecewise-constant command on ``knots`` knots from (end share, value) pieces."""
    v, begin = np.zeros(knots), 0
    for end, value in pieces:
        k = int(round(end * knots))
        v[begin:k], begin = value, k
    return v


def dive_guesses(knots: int) -> np.ndarray:
    """The planner's last guesses (``[capture] dive_guesses``): IPOPT's mean dive plan (``_DIVE_SURGE``,
    ``_DIVE_PITCH``, resampled onto ``knots`` by the knots' share of the horizon) and its bang-bang form,
    each also mirrored (surge and pitch negated: backing off nose-up, which reaches the same depth); yaw at
    zero.  Scaled commands, 4 x knots x 3."""
    share = (np.arange(knots) + 0.5) / knots
    template = (np.arange(12) + 0.5) / 12
    guesses = []
    for surge, pitch in (
        (np.interp(share, template, _DIVE_SURGE), np.interp(share, template, _DIVE_PITCH)),
        (_segments(knots, _DIVE_SURGE_BANG), _segments(knots, _DIVE_PITCH_BANG)),
    ):
        for sign in (1.0, -1.0):
            x = np.zeros((knots, 3))
            x[:, 0], x[:, 1] = sign * surge, sign * pitch
            guesses.append(x)
    return np.ascontiguousarray(guesses)


class Planner:
    """The compiled planner for one :class:`reachability.ReachProblem` (its hull, limits, tolerances, knots and
    yaw branch); ``target``: the arrival box as a share of the tolerances; ``budget``: residual evaluations
    per plan (the watchdog)."""

    def __init__(self, problem, target=0.8, max_iterations=30, shorten_iterations=8, restarts=2, first_horizon=0.0, first_step=0.2, resolution=0.05,
                 budget=4000, seed=0, horizon_growth=(1.0,), retry=0.0, surge_switches=(), dives=False, second=0.0):  # fmt: skip
        self.problem = problem
        self.target, self.max_iterations, self.restarts = float(target), int(max_iterations), int(restarts)
        self.shorten_iterations, self.first_horizon = int(shorten_iterations), float(first_horizon)
        self.first_step, self.resolution, self.budget, self.seed = (
            float(first_step),
            float(resolution),
            int(budget),
            int(seed),
        )
        self.horizon_growth = np.asarray(horizon_growth, float)
        self.retry = float(retry)
        self.second = float(second)
        knots = problem.params.knots
        self.guesses = deadline_guesses(knots, surge_switches)
        self.dives = dive_guesses(knots) if dives else np.zeros((0, knots, 3))
        self.evaluations = 0  # residual evaluations of the last call
        self.planned_by = "compiled"  # who makes its first plans (FallbackPlanner's says which one did)

    def _common(self, state0):
        pr = self.problem
        p = pr.params
        psi_origin = float(state0[4]) if pr.turn_origin is None else float(pr.turn_origin)
        return pr, p, psi_origin

    def earliest(self, state0, latest, start=0.0):
        """(T, commands knots x 3 in N / N m, error by ReachProblem's check); T = inf where no plan reaches p_h by
        ``latest`` (or its check fails)."""
        pr, p, psi_origin = self._common(state0)
        s0 = np.ascontiguousarray(state0, float)
        x = np.zeros((p.knots, 3))
        horizon, _, used = earliest_plan(
            pr.pp, pr.scenario.reference.kernel, float(start), s0, pr.limits, float(latest), p.knots, p.substeps,
            pr.m, pr.d, pr.G, psi_origin, bool(pr.free_turns), pr.scale, pr.path_limits, p.limit_tol, pr.los,
            pr.start_excess(s0), self.target, self.max_iterations, self.shorten_iterations, self.restarts,
            self.first_horizon, self.first_step,
            self.resolution, self.seed, self.budget, x, self.horizon_growth, self.retry, self.guesses, self.dives,
            self.second,
        )  # fmt: skip
        self.evaluations = int(used)
        if not math.isfinite(horizon):
            return math.inf, np.zeros((p.knots, 3)), math.inf
        err = pr.check(s0, horizon, x, start)
        if err > 1.0:
            return math.inf, np.zeros((p.knots, 3)), err
        return float(horizon), x * pr.limits, err

    def resolve(self, state0, horizon, x0, start=0.0, budget=None):
        """(scaled commands, error by ReachProblem's check) of one re-solve on ``horizon`` from ``x0``."""
        pr, p, psi_origin = self._common(state0)
        s0 = np.ascontiguousarray(state0, float)
        x = np.clip(np.array(x0, float).reshape(p.knots, 3), -1.0, 1.0)
        _, used = fixed_plan(
            pr.pp, pr.scenario.reference.kernel, float(start), s0, x, pr.limits, float(horizon), p.substeps,
            pr.m, pr.d, pr.G, psi_origin, bool(pr.free_turns), pr.scale, pr.path_limits, p.limit_tol, pr.los,
            pr.start_excess(s0), self.target, self.max_iterations, int(budget or self.budget),
        )  # fmt: skip
        self.evaluations = int(used)
        return x, pr.check(s0, horizon, x, start)
