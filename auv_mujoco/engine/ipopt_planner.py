"""The capture's planner by CasADi's IPOPT (issue 28): minimum time on the compiled planner's own commands.

``planner.Planner`` is a local search: from a long first horizon it shortens,
each step warm-started from the last reached commands, and at T_c = 2 s most
of the capture's misses are starts for which it finds no plan by 2 s.  This
planner solves the same arrival problem with the horizon T as a decision
variable (minimum time), by direct multiple shooting:

* the decision variables are T, the ``knots`` x 3 piecewise-constant commands
  scaled by the actuator limits (bounded to [-1, 1]) and the state at each
  knot; each interval is ``substeps`` classical RK4 steps of length
  T / (knots substeps) of Eq. (5) on the model hull (the problem's m, d, G;
  calm water), the compiled planner's parametrisation, so the plan is what
  the capture flies (:func:`casadi_rhs` is ``core.vehicle.paper_model``
  written in CasADi, :func:`casadi_rk4` ``plants.ode.rk4_step``; the test
  checks they agree to 1e-10);
* the constraints: the knots' states continue each other; after every RK4
  step |theta|, |u|, |q|, |r| within the path limits (with
  ``limits_from_start``, a limit the start already exceeds counts from the
  start's value); at T every arrival residual of
  ``reachability.scaled_errors`` (position, NED velocity, q, r, pitch and yaw
  off the tangent's, and with the problem's ``los`` the controller's LOS
  errors theta_e, phi_e, :func:`casadi_handover_los`) within ``target`` of its
  tolerance (0.8, the compiled planner's arrival box);
* the objective: T, plus ``regularisation`` times the squared distance of
  the commands from a reference (zero for a first plan, the flown plan for a
  re-solve, whose T is fixed);
* the first guess: the straight line from the start to p_h at T0 (positions,
  attitude and velocities interpolated, the yaw on the branch the arrival is
  taken on), clipped into the path limits, zero torque (the issue's
  prototype: as good as any warm start), with T0 the latest arrival, and
  where IPOPT finds no plan from there, 0.6 and 0.2 times it (``guesses``:
  on the pt-study's first 200 draws at T_c = 2 s, the latest arrival alone
  served 35 of the 41 starts the compiled planner misses, 1.2 s 3 more and
  0.4 s the last 3; benchmarks/bench_capture.py --pt).

A plan counts only where ``ReachProblem``'s own check of its commands (the
compiled RK4 flight, the exact target) passes.  IPOPT's watchdog is
``max_iter`` (deterministic: the same plan on every machine and executor)
and ``max_wall_time`` as a safety net set well above what ``max_iter`` takes,
which makes a plan machine-dependent only where it fires.  casadi (277 MB
installed) is an optional extra (``pip install auv-mujoco[ipopt]``), imported
here only when a planner is built.  The NLP is built once per distinct
problem (hull, limits, tolerances, knots, reference, LOS parameters) and
kept: the start, its time, the yaw branch and the bounds are its parameters.
"""

from __future__ import annotations

import math

import numpy as np

from ..schema.scenario import check_ipopt_planner
from .reachability import nearest_branch

TWO_PI = 2.0 * math.pi


def casadi_available() -> bool:
    """True where casadi is installed (the benchmark's test; a planner checks it with the scenario's check)."""
    from importlib.util import find_spec

    return find_spec("casadi") is not None


def wrap(ca, a):
    """(a + pi) mod 2 pi - pi, as Python's % (floored) computes it."""
    return a + math.pi - TWO_PI * ca.floor((a + math.pi) / TWO_PI) - math.pi


def casadi_rhs(ca, s, tau, m, d, G):
    """Eqs (4)-(5) in calm water: ``core.vehicle.paper_model`` with omega = 0, on CasADi symbols."""
    theta, psi, u, v, w, q, r = s[3], s[4], s[5], s[6], s[7], s[8], s[9]
    m11, m22, m33, m55, m66 = m
    d11, d22, d33, d55, d66 = d
    ct, st, cp, sp = ca.cos(theta), ca.sin(theta), ca.cos(psi), ca.sin(psi)
    return ca.vertcat(
        u * cp * ct + w * st * cp - v * sp,
        u * sp * ct + w * st * sp + v * cp,
        -u * st + w * ct,
        q,
        r / ct,
        (tau[0] + m22 * v * r - m33 * w * q - d11 * u) / m11,
        (-m11 * u * r - d22 * v) / m22,
        (m11 * u * q - d33 * w) / m33,
        (tau[1] - G * st - d55 * q + (m33 - m11) * u * w) / m55,
        (tau[2] - d66 * r + (m11 - m22) * u * v) / m66,
    )


def casadi_rk4(ca, f, s, tau, h):
    """One classical RK4 step (``plants.ode.rk4_step``'s order of operations) of the rate function ``f``."""
    h2 = 0.5 * h
    k1 = f(s, tau)
    k2 = f(s + h2 * k1, tau)
    k3 = f(s + h2 * k2, tau)
    k4 = f(s + h * k3, tau)
    return s + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


def casadi_reference(ca, rk, t):
    """p_h(t), p_h'(t) (``core.reference.reference_sample``) for the compiled reference's kernel ``rk``."""
    p, dp = [], []
    for axis in range(3):
        value = rk.offset[axis] + rk.rate[axis] * t
        rate = rk.rate[axis] + 0.0 * t
        for j in range(rk.n_terms[axis]):
            omega, phase, amplitude, a_omega, _ = (float(x) for x in rk.factors[axis, j])
            arg = omega * t + phase
            value = value + amplitude * ca.sin(arg)
            rate = rate + a_omega * ca.cos(arg)
        p.append(value)
        dp.append(rate)
    return p, dp


def casadi_handover_los(ca, s, p, dp, los):
    """(theta_e, phi_e, s_along) of ``reachability.handover_los`` at the state ``s`` towards p_h = ``p`` moving at
    ``dp``: ``guidance.along_track_point``'s target (lookahead rate 0, mirror 1: only its position matters for
    the two angles) and along-track error, and ``los.los_errors``' angles, on CasADi symbols."""
    _, lookahead, sign, _, _, aim, _, _ = los
    # approach_curvature (the braking-curve lookahead) is not written here: schema.check_capture_planner refuses
    # this planner with it on
    cap, slope_cot, capture_min, cap_inner, cap_outer, slope_knee, slope_cot_far, _, _ = aim
    speed = ca.sqrt(dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2])
    t = [dp[k] / speed for k in range(3)]
    e = [s[k] - p[k] for k in range(3)]
    along = e[0] * t[0] + e[1] * t[1] + e[2] * t[2]
    cross = [e[k] - along * t[k] for k in range(3)]
    look = lookahead
    if capture_min > 0.0 or cap_outer >= 0.0:
        cross2 = cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]
        if capture_min > 0.0:
            if lookahead <= 0.0:
                look = capture_min
            else:
                p2 = lookahead * lookahead
                look = ca.sqrt(capture_min**2 + (p2 - capture_min**2) * ca.exp(-cross2 / p2))
        if cap_outer >= 0.0:
            # the tiny shift keeps sqrt's derivative finite on the path (the ramp is clipped to 1 there)
            ramp = (cap_outer - ca.sqrt(cross2 + 1e-300)) / (cap_outer - cap_inner)
            cap = cap * ca.fmin(ca.fmax(ramp, 0.0), 1.0)
    if slope_cot > 0.0:
        c2 = slope_cot * slope_cot
        qz = cross[2]
        extra = c2 * qz * qz
        if math.isfinite(slope_knee):
            far = c2 * slope_knee**2 + slope_cot_far**2 * (qz * qz - slope_knee**2)
            extra = ca.if_else(ca.fabs(qz) <= slope_knee, extra, far)
        look = ca.sqrt(look * look + extra)
    a = (ca.fmin(along, cap) if math.isfinite(aim[0]) else along) + look  # aim[0]: the cap before its ramp
    target = [p[k] + a * t[k] for k in range(3)]
    theta, psi = s[3], s[4]
    ct, st, cp, sp = ca.cos(theta), ca.sin(theta), ca.cos(psi), ca.sin(psi)
    dx, dy, dz = (sign * (s[k] - target[k]) for k in range(3))
    xe = dx * cp * ct + dy * sp * ct - dz * st
    ye = -dx * sp + dy * cp
    ze = dx * cp * st + dy * sp * st + dz * ct
    theta_e = ca.atan2(ze, ca.sqrt(xe * xe + ye * ye))
    return theta_e, wrap(ca, ca.atan2(ye, xe)), along


_SOLVERS: dict = {}  # the built NLPs, by problem key (a pt-study builds one per T_c, not one per run)


class IpoptPlanner:
    """The IPOPT planner for one :class:`reachability.ReachProblem` (the module docstring), with
    :class:`planner.Planner`'s interface: ``earliest`` and ``resolve``; ``evaluations`` holds the last call's
    IPOPT iterations."""

    def __init__(self, problem, target=0.8, max_iter=300, max_wall_time=5.0, regularisation=1e-4,
                 shortest=0.05, guesses=(1.0, 0.6, 0.2)):  # fmt: skip
        check_ipopt_planner(problem.scenario.vehicle_model)
        self.problem = problem
        self.target, self.max_iter, self.max_wall_time = float(target), int(max_iter), float(max_wall_time)
        self.regularisation, self.shortest = float(regularisation), float(shortest)
        self.guesses = tuple(float(g) for g in guesses)  # T0 of the straight-line guesses, times the latest arrival
        self.evaluations = 0
        self.status = ""  # IPOPT's return status of the last call

    def _key(self):
        pr = self.problem
        p = pr.params
        rk = pr.scenario.reference.kernel
        return (pr.m, pr.d, pr.G, tuple(pr.limits), tuple(pr.scale), p.knots, p.substeps, bool(pr.free_turns),
                tuple(pr.los[:5]) + tuple(pr.los[5]) + tuple(pr.los[6:]), rk.offset, rk.rate, rk.factors.tobytes(), rk.n_terms,
                self.target, self.max_iter, self.max_wall_time, self.regularisation)  # fmt: skip

    def build(self) -> None:
        """Build this problem's NLP now (it is built on first use otherwise, and kept for every planner of the
        same problem): a benchmark times the solves apart from the build."""
        self._solver()

    def _solver(self):
        key = self._key()
        if key not in _SOLVERS:
            _SOLVERS[key] = self._build()
        return _SOLVERS[key]

    def _build(self):
        import casadi as ca

        pr = self.problem
        p = pr.params
        n, sub = p.knots, p.substeps
        x = ca.SX.sym("x", 10)
        tau = ca.SX.sym("tau", 3)
        f = ca.Function("rate", [x, tau], [casadi_rhs(ca, x, tau, pr.m, pr.d, pr.G)])
        h = ca.SX.sym("h")
        s, path = x, []
        for _ in range(sub):
            s = casadi_rk4(ca, f, s, tau, h)
            path.append(ca.vertcat(s[3], s[5], s[8], s[9]))
        interval = ca.Function("interval", [x, tau, h], [s, ca.vertcat(*path)])

        T = ca.SX.sym("T")
        U = ca.SX.sym("U", 3, n)  # scaled commands, column i: interval i
        X = ca.SX.sym("X", 10, n)  # the state at the end of interval i
        s0 = ca.SX.sym("s0", 10)
        start = ca.SX.sym("start")
        psi_origin = ca.SX.sym("psi_origin")
        U0 = ca.SX.sym("U0", 3, n)
        limits = [float(v) for v in pr.limits]
        hs = T / (n * sub)
        continuity, paths = [], []
        state = s0
        for i in range(n):
            command = ca.vertcat(U[0, i] * limits[0], U[1, i] * limits[1], U[2, i] * limits[2])
            end, peaks = interval(state, command, hs)
            continuity.append(end - X[:, i])
            paths.append(peaks)
            state = X[:, i]
        final = X[:, n - 1]
        pos, dp = casadi_reference(ca, pr.scenario.reference.kernel, start + T)
        theta_path = -ca.atan2(dp[2], ca.sqrt(dp[0] * dp[0] + dp[1] * dp[1]))
        psi_path = ca.atan2(dp[1], dp[0])
        if not pr.free_turns:
            psi_path = psi_origin + wrap(ca, psi_path - psi_origin)
        theta, psi, u, v, w = final[3], final[4], final[5], final[6], final[7]
        ct, st, cp, sp = ca.cos(theta), ca.sin(theta), ca.cos(psi), ca.sin(psi)
        ned = [u * cp * ct + w * st * cp - v * sp, u * sp * ct + w * st * sp + v * cp, -u * st + w * ct]
        yaw = wrap(ca, psi - psi_path) if pr.free_turns else psi - psi_path
        errors = [final[k] - pos[k] for k in range(3)] + [ned[k] - dp[k] for k in range(3)]
        errors += [final[8], final[9], theta - theta_path, yaw]
        arrival = [errors[k] / float(pr.scale[k]) for k in range(10)]
        one_sided = 0  # trailing arrival rows bounded above only (the handover's ahead row: behind p_h is free)
        if pr.los[0] > 0.5:
            theta_e, phi_e, along = casadi_handover_los(ca, final, pos, dp, pr.los)
            arrival += [theta_e / float(pr.los[3]), phi_e / float(pr.los[4])]
            if math.isfinite(pr.los[6]):
                arrival.append((along + float(pr.los[7])) / float(pr.los[6]))
                one_sided = 1
        w_all = ca.vertcat(T, ca.vec(U), ca.vec(X))
        g = ca.vertcat(*continuity, *paths, *arrival)
        objective = T + self.regularisation * ca.sumsqr(U - U0)
        nlp = {"x": w_all, "p": ca.vertcat(s0, start, psi_origin, ca.vec(U0)), "f": objective, "g": g}
        options = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": self.max_iter,
            "ipopt.max_wall_time": self.max_wall_time,
        }
        solver = ca.nlpsol("capture_ipopt", "ipopt", nlp, options)
        return {"solver": solver, "interval": interval, "n_path": 4 * sub * n, "n_arrival": len(arrival),
                "one_sided": one_sided}  # fmt: skip

    def _bounds(self, state0, t_lo, t_hi):
        """(lbx, ubx, lbg, ubg) for a start: T in [t_lo, t_hi], commands in [-1, 1], the knots' pitch inside
        the pitch limit, the path limits (``ReachProblem.start_limits``) after every RK4 step, the arrival box."""
        p = self.problem.params
        n, sub = p.knots, p.substeps
        built = self._solver()
        lim = self.problem.start_limits(state0)
        lbx = np.concatenate([[t_lo], -np.ones(3 * n), np.full(10 * n, -np.inf)])
        ubx = np.concatenate([[t_hi], np.ones(3 * n), np.full(10 * n, np.inf)])
        pitch = 1 + 3 * n + 3 + 10 * np.arange(n)  # the knots' theta: their rates' r / cos(theta) stays finite
        lbx[pitch], ubx[pitch] = -lim[0], lim[0]
        step = np.array([lim[0], lim[1], lim[2], lim[2]])
        path = np.tile(step, sub * n)
        arrival = np.full(built["n_arrival"], self.target)
        lower = -arrival
        lower[built["n_arrival"] - built["one_sided"] :] = -np.inf
        lbg = np.concatenate([np.zeros(10 * n), -path, lower])
        ubg = np.concatenate([np.zeros(10 * n), path, arrival])
        return lbx, ubx, lbg, ubg

    def _psi_origin(self, state0) -> float:
        pr = self.problem
        return float(state0[4]) if pr.turn_origin is None else float(pr.turn_origin)

    def straight_guess(self, state0, horizon, start, lim) -> np.ndarray:
        """The knots' states on the straight line from ``state0`` to p_h(start + horizon) (attitude towards the
        tangent's on the arrival's branch, velocities towards surge at the path's speed), clipped into ``lim``."""
        pr = self.problem
        n = pr.params.knots
        p_goal, v_goal, theta_goal, psi_goal = pr.target(start + horizon)
        psi_goal = nearest_branch(psi_goal, self._psi_origin(state0) if not pr.free_turns else float(state0[4]))
        goal = np.array([*p_goal, theta_goal, psi_goal, float(np.linalg.norm(v_goal)), 0.0, 0.0, 0.0, 0.0])
        share = (np.arange(n) + 1.0) / n
        X = np.asarray(state0, float)[None, :] + share[:, None] * (goal - np.asarray(state0, float))[None, :]
        X[:, 3] = np.clip(X[:, 3], -lim[0], lim[0])
        X[:, 5] = np.clip(X[:, 5], -lim[1], lim[1])
        X[:, 8:10] = np.clip(X[:, 8:10], -lim[2], lim[2])
        return X

    def _solve(self, state0, start, t_lo, t_hi, T0, U_guess, X_guess, U_ref):
        built = self._solver()
        lbx, ubx, lbg, ubg = self._bounds(state0, t_lo, t_hi)
        n = self.problem.params.knots
        x0 = np.concatenate([[T0], np.ravel(U_guess), np.ravel(X_guess)])  # U row i = interval i (ca.vec: column)
        x0 = np.clip(x0, lbx, ubx)
        params = np.concatenate([state0, [start, self._psi_origin(state0)], np.ravel(U_ref)])
        sol = built["solver"](x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=params)
        stats = built["solver"].stats()
        self.evaluations = int(stats.get("iter_count", 0))
        self.status = str(stats.get("return_status", ""))
        w = np.asarray(sol["x"], float).ravel()
        return float(w[0]), np.clip(w[1 : 1 + 3 * n].reshape(n, 3), -1.0, 1.0)

    def from_guess(self, state0, latest, T0, commands=None, start=0.0):
        """(T, scaled commands knots x 3) of one minimum-time solve with T in [shortest, ``latest``], from the
        straight-line guess on ``T0`` (:meth:`straight_guess`) and ``commands`` (scaled; None: zero torque) as
        the commands' guess.  Not checked: a plan counts where ``ReachProblem.check`` passes (:meth:`earliest`
        checks it; ``benchmarks/pt_earliest_arrival.py``'s multistart witness calls this with its own guesses)."""
        n = self.problem.params.knots
        s0 = np.asarray(state0, float)
        X = self.straight_guess(s0, float(T0), float(start), self.problem.start_limits(s0))
        U = np.zeros((n, 3)) if commands is None else np.asarray(commands, float).reshape(n, 3)
        return self._solve(s0, float(start), self.shortest, float(latest), float(T0), U, X, np.zeros((n, 3)))

    def earliest(self, state0, latest, start=0.0):
        """(T, commands knots x 3 in N / N m, error by ReachProblem's check); T = inf where IPOPT finds no plan
        by ``latest`` or its plan fails the check."""
        pr = self.problem
        n = pr.params.knots
        s0 = np.asarray(state0, float)
        iterations, err = 0, math.inf
        for share in self.guesses:
            T0 = max(self.shortest, share * float(latest))
            T, x = self.from_guess(s0, latest, T0, start=start)
            iterations += self.evaluations
            if math.isfinite(T) and T <= latest:
                err = pr.check(s0, T, x, start)
                if err <= 1.0:
                    self.evaluations = iterations
                    return T, x * pr.limits, err
        self.evaluations = iterations
        return math.inf, np.zeros((n, 3)), err

    def resolve(self, state0, horizon, x0, start=0.0, budget=None):
        """(scaled commands, error by ReachProblem's check) of one re-solve on the fixed ``horizon`` from ``x0``
        (its knots' states flown from ``state0``); ``budget`` is the compiled planner's and not used."""
        pr = self.problem
        n = pr.params.knots
        s0 = np.asarray(state0, float)
        U = np.clip(np.asarray(x0, float).reshape(n, 3), -1.0, 1.0)
        interval = self._solver()["interval"]
        X, s = np.empty((n, 10)), s0
        h = float(horizon) / (n * pr.params.substeps)
        for i in range(n):
            s = np.asarray(interval(s, U[i] * pr.limits, h)[0], float).ravel()
            X[i] = s
        if not np.all(np.isfinite(X)):
            X = self.straight_guess(s0, float(horizon), float(start), self.problem.start_limits(s0))
        _, x = self._solve(s0, float(start), float(horizon), float(horizon), float(horizon), U, X, U)
        return x, pr.check(s0, horizon, x, start)


class FallbackPlanner:
    """``[capture] planner = "compiled+ipopt"``: the compiled planner first; IPOPT where it finds no first plan
    by the latest arrival.  A run the compiled planner serves calls IPOPT never (its flight is the compiled
    one's, bit for bit); a run IPOPT planned re-solves by the compiled planner, warm-started from the flown
    plan, and by IPOPT where that does not reach p_h.  ``planned_by``: who made the last first plan ("compiled",
    "ipopt", or None: no plan)."""

    def __init__(self, compiled, ipopt):
        self.compiled, self.ipopt = compiled, ipopt
        self.problem = compiled.problem
        self.planned_by: str | None = None
        self.evaluations = 0

    def earliest(self, state0, latest, start=0.0):
        T, commands, err = self.compiled.earliest(state0, latest, start)
        self.evaluations = self.compiled.evaluations
        self.planned_by = "compiled" if math.isfinite(T) else None
        if self.planned_by is None:
            T_i, commands_i, err_i = self.ipopt.earliest(state0, latest, start)
            if math.isfinite(T_i):
                self.planned_by = "ipopt"
                return T_i, commands_i, err_i
        return T, commands, err

    def resolve(self, state0, horizon, x0, start=0.0, budget=None):
        x, err = self.compiled.resolve(state0, horizon, x0, start, budget)
        self.evaluations = self.compiled.evaluations
        if err > 1.0 and self.planned_by == "ipopt":
            x_i, err_i = self.ipopt.resolve(state0, horizon, x0, start)
            if err_i <= 1.0:
                return x_i, err_i
        return x, err
