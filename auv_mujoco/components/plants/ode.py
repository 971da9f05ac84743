"""The analytic plant: Eqs (4)-(5) integrated by fixed-step RK4.

Over each sampling period the applied torques and Delta are held (ZOH);
the disturbance omega(t) is evaluated at each RK4 stage's time.  The period
is split into ``simulation.substeps`` RK4 steps.  ``solve_ivp`` serves as
the accuracy reference in the tests (``tests/test_plant.py``).

The blocks (:func:`rhs`, :func:`rk4_step`, :func:`advance`) are compiled
scalar functions (``auv_mujoco.core.jit``) that the compiled closed loop
(``auv_mujoco.engine.kernel``) calls; :class:`AnalyticPlant` puts the same
functions behind the :class:`~auv_mujoco.components.plants.base.Plant` interface for
the Python loop.  The model itself (:class:`PlantKernel`, :func:`rhs`, :func:`state_check` and the
failure codes) is ``core.ode_model``'s, shared with ``plants.paper_current`` and re-exported here.
"""

from __future__ import annotations

from ...base.errors import SimulationFailure
from ...core.disturbance import disturbance
from ...core.jit import Entry, compiled
from ...core.ode_model import DIVERGED, OK, PITCH_LIMIT, PlantKernel, failure_reason, plant_kernel, rhs, state_check
from ...core.vehicle import effective_parameters
from .base import PAPER_HULLS, Plant, PlantKernelSpec, PlantState
from .paper_current import PaperCurrentPlant
from .remus_ode import RemusAnalyticPlant


@compiled
def axpy(s, h, k):
    """s + h k for the 10-entry state."""
    return (
        s[0] + h * k[0],
        s[1] + h * k[1],
        s[2] + h * k[2],
        s[3] + h * k[3],
        s[4] + h * k[4],
        s[5] + h * k[5],
        s[6] + h * k[6],
        s[7] + h * k[7],
        s[8] + h * k[8],
        s[9] + h * k[9],
    )


@compiled
def rk4_combine(s, h6, k1, k2, k3, k4):
    """s + h/6 (k1 + 2 (k2 + k3) + k4), entry by entry."""
    return (
        s[0] + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
        s[1] + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
        s[2] + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
        s[3] + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3]),
        s[4] + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4]),
        s[5] + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5]),
        s[6] + h6 * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6]),
        s[7] + h6 * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7]),
        s[8] + h6 * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8]),
        s[9] + h6 * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9]),
    )


@compiled
def rk4_step(pp, t, s, h, tau, m, d, G, phase, t_end):
    """One classical RK4 step of length h from time t; ``t_end`` is the time
    of the last stage (the exact sample time on a period's last step).  The
    two mid-point stages share omega(t + h/2)."""
    h2 = 0.5 * h
    omega_start = disturbance(pp.disturbance, t, pp.scale, phase)
    omega_mid = disturbance(pp.disturbance, t + h2, pp.scale, phase)
    omega_end = disturbance(pp.disturbance, t_end, pp.scale, phase)
    k1 = rhs(pp, s, tau, omega_start, m, d, G)
    k2 = rhs(pp, axpy(s, h2, k1), tau, omega_mid, m, d, G)
    k3 = rhs(pp, axpy(s, h2, k2), tau, omega_mid, m, d, G)
    k4 = rhs(pp, axpy(s, h, k3), tau, omega_end, m, d, G)
    return rk4_combine(s, h / 6.0, k1, k2, k3, k4)


@compiled
def advance(pp, s, t0, k, tau, delta, phase):
    """The state at sample k + 1 from the state ``s`` at sample k: ``substeps``
    RK4 steps with ``tau`` and the uncertainty ``delta`` (11 values, Eq. (8))
    held.  Returns (state, OK / DIVERGED / PITCH_LIMIT)."""
    m, d, G = effective_parameters(pp.m, pp.d, pp.restoring, delta)
    # time from the sample count, not accumulated: no drift over 40000 samples
    t = t0 + k * pp.dt
    t_next = t0 + (k + 1) * pp.dt
    h = pp.dt / pp.substeps
    for j in range(pp.substeps):
        t_end = t_next if j == pp.substeps - 1 else t + h
        s = rk4_step(pp, t, s, h, tau, m, d, G, phase, t_end)
        t = t + h
    return s, state_check(s)


@compiled
def state_row(states, r):
    """Row r of an (N, 10) state array as the (eta, nu) tuple the blocks take."""
    return (
        states[r, 0],
        states[r, 1],
        states[r, 2],
        states[r, 3],
        states[r, 4],
        states[r, 5],
        states[r, 6],
        states[r, 7],
        states[r, 8],
        states[r, 9],
    )


@compiled
def advance_row(pp, states, r, t0, k, taus, deltas, phases, codes):
    """Advance plant r of an (N, 10) state array from sample k to k + 1, in place."""
    tau = (taus[r, 0], taus[r, 1], taus[r, 2])
    d = deltas[r]
    delta = (d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7], d[8], d[9], d[10])
    new, code = advance(pp, state_row(states, r), t0, k, tau, delta, phases[r])
    for i in range(10):
        states[r, i] = new[i]
    codes[r] = code


@compiled
def advance_many(pp, states, t0, k, taus, deltas, phases, codes):
    """Advance N plants from sample k to k + 1 with given inputs, in place.

    ``states`` (N, 10) of (eta, nu); ``taus`` (N, 3) the applied torques;
    ``deltas`` (N, 11) the uncertainty of the period; ``phases`` (N,) the
    disturbance phases; ``codes`` (N,) receives OK / DIVERGED / PITCH_LIMIT.
    A plant whose code is not OK keeps the state it reached.  (For vector
    environments: one call per sampling period for all N vehicles.)
    """
    for r in range(states.shape[0]):
        advance_row(pp, states, r, t0, k, taus, deltas, phases, codes)


class AnalyticPlant(Plant):
    """Eqs (4)-(5) with model uncertainty, disturbance and ZOH inputs
    (``vehicle.model = "remus100"`` builds a :class:`~.remus_ode.RemusAnalyticPlant`, a current on the
    paper vehicle a :class:`~.paper_current.PaperCurrentPlant`)."""

    def __new__(cls, scenario):
        if cls is AnalyticPlant and scenario.vehicle_model == "remus100":
            return RemusAnalyticPlant(scenario)
        if cls is AnalyticPlant and scenario.current.active:
            return PaperCurrentPlant(scenario)
        return super().__new__(cls)

    @classmethod
    def compiled_loop(cls, scenario) -> str | None:
        """The 5-DOF plant's loop; REMUS 100's with the allocation at the measured speed; none for a current
        on the paper vehicle (``paper_current``) or REMUS 100's water-speed allocation."""
        if scenario.vehicle_model == "remus100":
            return "remus100-analytic" if scenario.actuators.allocation_speed == "measured" else None
        return None if scenario.current.active else "analytic-5dof"

    @classmethod
    def capture_hull(cls, scenario) -> str | None:
        """The paper vehicle on the 5-DOF loop: this plant's own model (Eq. (5), or the roll-constrained body;
        Delta aside); none for REMUS 100 or a current (plans are solved in calm water)."""
        if scenario.vehicle_model in PAPER_HULLS and cls.compiled_loop(scenario) == "analytic-5dof":
            return scenario.vehicle_model
        return None

    @classmethod
    def kernel_spec(cls, scenario) -> PlantKernelSpec:
        """:func:`advance` with the scenario's :func:`plant_kernel` (a subclass may bring another kernel)."""
        return PlantKernelSpec(advance, plant_kernel(scenario), failure_reason)

    def __init__(self, scenario):
        # the kernel the Python loop runs: this class's (a subclass with a new advance keeps its parent's)
        spec = type(self).kernel_spec(scenario) or AnalyticPlant.kernel_spec(scenario)
        self.kernel = spec.params
        self._reason = spec.failure_reason
        self.dt = scenario.simulation.dt
        self.phase = float(scenario.disturbance.phase)
        self._t0 = 0.0
        self._k = 0
        self._s = None
        self._advance = Entry(spec.advance)

    def reset(self, eta, nu, t=0.0):
        self._t0 = float(t)
        self._k = 0
        self._s = tuple(float(x) for x in eta) + tuple(float(x) for x in nu)
        return self.state

    @property
    def state(self):
        s = self._s
        return PlantState(self._t0 + self._k * self.dt if self._k else self._t0, s[:5], s[5:])

    def advance(self, tau, delta):
        s, code = self._advance(
            self.kernel,
            self._s,
            self._t0,
            self._k,
            tuple(float(x) for x in tau),
            tuple(float(x) for x in delta),
            self.phase,
        )
        if code != OK:
            raise SimulationFailure("plant", self._reason(code, s))
        self._k += 1
        self._s = s
        return self.state


__all__ = [
    "AnalyticPlant",
    "PlantKernel",
    "plant_kernel",
    "OK",
    "DIVERGED",
    "PITCH_LIMIT",
    "failure_reason",
    "state_check",
    "advance",
    "advance_many",
    "advance_row",
    "state_row",
    "rk4_step",
    "rhs",
]
