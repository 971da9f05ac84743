"""A plant plugin with a compiled kernel: the paper's vehicle, Eqs (4)-(5), with quadratic drag added.

    M nu' = ... (5) ... - D_q |nu| nu,   D_q = diag(dq_u, dq_v, dq_w, dq_q, dq_r)

(Fossen 2021, Sec. 6.4: the drag of a streamlined hull grows with the
square of the speed; the paper keeps the linear term only.)  Integrated by
classical RK4 (the built-in plant's ``axpy`` and ``rk4_combine``) with
``simulation.substeps`` steps per sampling period, the
torques and Delta held, omega(t) at each stage's time, as the built-in
analytic plant does.  With ``dq = 0`` it is that plant, computed by other
code: ``tests/test_compiled_plugins.py`` checks the two against each other.

:func:`quadratic_drag_advance` is the kernel; :class:`QuadraticDragPlant`
declares it (``kernel_spec``) and runs it for the Python loop too
(``AnalyticPlant``'s interface, which reads the spec).
"""

from __future__ import annotations

from typing import NamedTuple

from auv_mujoco.components.plants.base import PlantKernelSpec
from auv_mujoco.components.plants.ode import AnalyticPlant, axpy, failure_reason, rk4_combine, state_check
from auv_mujoco.core.disturbance import MODELS, disturbance
from auv_mujoco.core.jit import compiled
from auv_mujoco.core.vehicle import effective_parameters, paper_model


class QuadraticDragKernel(NamedTuple):
    m: tuple
    d: tuple
    dq: tuple
    restoring: float
    disturbance: int
    scale: float
    dt: float
    substeps: int


@compiled
def rates(s, tau, omega, m, d, dq, G):
    """(eta', nu'): Eqs (4)-(5), then the quadratic drag of each velocity."""
    r = paper_model(s, tau, omega, m, d, G)
    u, v, w, q, rr = s[5], s[6], s[7], s[8], s[9]
    return (
        r[0],
        r[1],
        r[2],
        r[3],
        r[4],
        r[5] - dq[0] * abs(u) * u / m[0],
        r[6] - dq[1] * abs(v) * v / m[1],
        r[7] - dq[2] * abs(w) * w / m[2],
        r[8] - dq[3] * abs(q) * q / m[3],
        r[9] - dq[4] * abs(rr) * rr / m[4],
    )


@compiled
def quadratic_drag_advance(p, s, t0, k, tau, delta, phase):
    """The state at sample k + 1 from ``s`` at sample k (the contract of ``PlantKernelSpec``)."""
    m, d, G = effective_parameters(p.m, p.d, p.restoring, delta)
    h = p.dt / p.substeps
    t = t0 + k * p.dt
    for j in range(p.substeps):
        w0 = disturbance(p.disturbance, t, p.scale, phase)
        w1 = disturbance(p.disturbance, t + 0.5 * h, p.scale, phase)
        w2 = disturbance(p.disturbance, t + h, p.scale, phase)
        k1 = rates(s, tau, w0, m, d, p.dq, G)
        k2 = rates(axpy(s, 0.5 * h, k1), tau, w1, m, d, p.dq, G)
        k3 = rates(axpy(s, 0.5 * h, k2), tau, w1, m, d, p.dq, G)
        k4 = rates(axpy(s, h, k3), tau, w2, m, d, p.dq, G)
        s = rk4_combine(s, h / 6.0, k1, k2, k3, k4)
        t = t0 + k * p.dt + (j + 1) * h
    return s, state_check(s)


class QuadraticDragPlant(AnalyticPlant):
    """The paper's vehicle with quadratic drag (the module docstring); a subclass sets other :attr:`DQ`."""

    DQ = (10.0, 30.0, 30.0, 5.0, 5.0)
    """Quadratic drag coefficients of u, v, w (N s^2/m^2), q, r (N m s^2)."""

    @classmethod
    def compiled_loop(cls, scenario):
        return "analytic-5dof" if scenario.vehicle_model == "paper-5dof" and not scenario.current.active else None

    @classmethod
    def kernel_spec(cls, scenario) -> PlantKernelSpec:
        sim = scenario.simulation
        params = QuadraticDragKernel(
            tuple(float(x) for x in scenario.vehicle.m),
            tuple(float(x) for x in scenario.vehicle.d),
            tuple(float(x) for x in cls.DQ),
            float(scenario.vehicle.restoring),
            MODELS[scenario.disturbance.model],
            float(scenario.disturbance.scale),
            float(sim.dt),
            int(sim.substeps),
        )
        return PlantKernelSpec(quadratic_drag_advance, params, failure_reason)
