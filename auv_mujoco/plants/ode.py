"""The analytic plant: Eqs (4)-(5) integrated by fixed-step RK4.

Over each sampling period the applied torques and Delta are held (ZOH);
the disturbance omega(t) is evaluated at each RK4 stage's time.  The period
is split into ``simulation.substeps`` RK4 steps.  ``solve_ivp`` serves as
the accuracy reference in the tests (``tests/test_plant.py``).
"""

from __future__ import annotations

from ..current import CurrentProcess
from ..disturbance import DISTURBANCES
from ..errors import SimulationFailure
from ..vehicle import effective_parameters, kinematics, paper_model
from ..xp import SCALAR
from .base import Plant, PlantState


def make_rhs(xp, scenario):
    """f(t, state, tau, m, d, G) -> state' for the scenario's vehicle model."""
    disturbance = DISTURBANCES[scenario.disturbance.model]
    scale = scenario.disturbance.scale
    phase = scenario.disturbance.phase
    model = scenario.vehicle_model
    # RK4's two mid-point stages, and one step's end and the next one's start,
    # share a time: a one-entry cache halves the disturbance evaluations.
    cache = [None, None]

    def omega_at(t):
        if cache[0] == t:
            return cache[1]
        omega = disturbance(xp, t, scale, phase)
        cache[0], cache[1] = t, omega
        return omega

    if model == "roll-constrained":
        from ..vehicle import roll_constrained_dynamics

        m44 = scenario.plant.m44

        def rhs(t, s, tau, m, d, G):
            x, y, z, theta, psi, u, v, w, q, r = s
            return kinematics(xp, theta, psi, u, v, w, q, r) + roll_constrained_dynamics(
                xp, theta, u, v, w, q, r, tau, omega_at(t), m, d, G, m44)
    else:
        def rhs(t, s, tau, m, d, G):
            # omega_at inlined: this runs 4 times a sample
            if cache[0] == t:
                omega = cache[1]
            else:
                omega = disturbance(xp, t, scale, phase)
                cache[0], cache[1] = t, omega
            return paper_model(xp, s, tau, omega, m, d, G)

    if scenario.current.active:
        if xp is not SCALAR:
            from ..errors import ScenarioError
            raise ScenarioError("current.speed", scenario.current.speed, "0 in batches (single runs only)")
        return with_current(rhs, CurrentProcess(scenario.current, scenario.simulation.dt, scenario.simulation.seed))
    return rhs


def with_current(rhs, current):
    """The paper vehicle in a current: hull forces on nu_r = nu - nu_c, nu' = nu_c' + f(nu_r).

    nu_c = R^T v_c(z) with R = R_z(psi) R_y(theta); its rate is nu_c x omega + R^T v_c'(z) z', with the
    body's angular velocity omega = (-r tan(theta), q, r) of that attitude.  The current process is the
    returned function's ``current`` (the plant steps it after each period).
    """
    import math

    def rhs_current(t, s, tau, m, d, G):
        x, y, z, theta, psi, u, v, w, q, r = s
        f, df = current.factor(z)
        cn, ce, cd = current.ned.tolist()
        ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
        a = cp * cn + sp * ce
        bu, bv, bw = ct * a - st * cd, -sp * cn + cp * ce, st * a + ct * cd  # R^T v_c at factor 1
        uc, vc, wc = f * bu, f * bv, f * bw
        k = rhs(t, (x, y, z, theta, psi, u - uc, v - vc, w - wc, q, r), tau, m, d, G)
        zdot = k[2] + f * cd
        p = -r * st / ct
        return (k[0] + f * cn, k[1] + f * ce, zdot, k[3], k[4],
                k[5] + vc * r - wc * q + df * zdot * bu,
                k[6] + wc * p - uc * r + df * zdot * bv,
                k[7] + uc * q - vc * p + df * zdot * bw,
                k[8], k[9])

    rhs_current.current = current
    return rhs_current


def _axpy(s, h, k):
    """s + h k for the 10-entry state, unrolled (a generator costs 3x as much)."""
    s0, s1, s2, s3, s4, s5, s6, s7, s8, s9 = s
    k0, k1, k2, k3, k4, k5, k6, k7, k8, k9 = k
    return (s0 + h * k0, s1 + h * k1, s2 + h * k2, s3 + h * k3, s4 + h * k4,
            s5 + h * k5, s6 + h * k6, s7 + h * k7, s8 + h * k8, s9 + h * k9)


def rk4_step(rhs, t, s, h, tau, m, d, G, t_end=None):
    """One classical RK4 step of length h from time t.

    ``t_end`` (default t + h) is the time of the last stage; passing the
    exact sample time keeps the disturbance cache hitting across steps.
    """
    h2 = 0.5 * h
    t_mid = t + h2
    k1 = rhs(t, s, tau, m, d, G)
    k2 = rhs(t_mid, _axpy(s, h2, k1), tau, m, d, G)
    k3 = rhs(t_mid, _axpy(s, h2, k2), tau, m, d, G)
    k4 = rhs(t + h if t_end is None else t_end, _axpy(s, h, k3), tau, m, d, G)
    h6 = h / 6.0
    return tuple([a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4)])


class AnalyticPlant(Plant):
    """Eqs (4)-(5) with model uncertainty, disturbance and ZOH inputs
    (``vehicle.model = "remus100"`` builds a :class:`~.remus_ode.RemusAnalyticPlant`)."""

    def __new__(cls, scenario, xp=SCALAR):
        if scenario.vehicle_model == "remus100":
            from .remus_ode import RemusAnalyticPlant

            if xp is not SCALAR:
                from ..errors import ScenarioError
                raise ScenarioError("vehicle.model", "remus100", "single runs only (batches use the paper vehicle)")
            return RemusAnalyticPlant(scenario)
        return super().__new__(cls)

    def __init__(self, scenario, xp=SCALAR):
        self.xp = xp
        self.dt = scenario.simulation.dt
        self.substeps = scenario.simulation.substeps
        self.h = self.dt / self.substeps
        self.m = scenario.vehicle.m
        self.d = scenario.vehicle.d
        self.restoring = scenario.vehicle.restoring
        self.rhs = make_rhs(xp, scenario)
        self.current = getattr(self.rhs, "current", None)
        self._t = 0.0
        self._s = None
        self._k = 0
        self._delta = None
        self._params = None

    def reset(self, eta, nu, t=0.0):
        self._t0 = t
        self._k = 0
        self._t = t
        self._s = tuple(eta) + tuple(nu)
        if self.current is not None:
            self.current.reset()
        return self.state

    @property
    def state(self):
        s = self._s
        return PlantState(self._t, s[:5], s[5:])

    def advance(self, tau, delta):
        if delta is not self._delta:  # constant Delta is one tuple: compute (8) once
            self._delta = delta
            self._params = effective_parameters(self.m, self.d, self.restoring, delta)
        m, d, G = self._params
        s = self._s
        t = self._t
        h = self.h
        self._k += 1
        # Time from the sample count, not accumulated: no drift over 40000 steps.
        t_next = self._t0 + self._k * self.dt
        for j in range(self.substeps):
            last = j == self.substeps - 1
            s = rk4_step(self.rhs, t, s, h, tau, m, d, G, t_next if last else None)
            t = t + h
        self._t = t_next
        if self.current is not None:
            self.current.step()
        if self.xp is SCALAR:
            total = sum(s)  # inf or nan in any entry (or a sum past 1e308: diverged) makes it non-finite
            if total - total != 0.0:
                raise SimulationFailure("plant", f"non-finite (diverged) state {s}")
            if not abs(s[3]) < 1.5707963267948966:
                raise SimulationFailure("plant", f"pitch theta = {s[3]:.4f} rad reached +-pi/2 (Assumption 4)")
        self._s = s
        return PlantState(t_next, s[:5], s[5:])
