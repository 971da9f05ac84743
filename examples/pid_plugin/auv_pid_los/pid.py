"""A PID on the line-of-sight errors to a point ahead on the reference.

The target p_t is p_h moved ``lookahead`` metres along its tangent; seen from
the vehicle (the target-ahead convention e = R^T (p_t - p)) it lies at range
rho, elevation theta_e and azimuth phi_e.  Each channel is a PID:

    tau_u =  kp_u (rho - rho_d) + ki_u I_u + kd_u (|p_t'| - u)     (rho' ~ |p_t'| - u)
    tau_q = -kp_q theta_e      - ki_q I_q - kd_q q                  (pitch up raises theta_e)
    tau_r =  kp_r phi_e        + ki_r I_r - kd_r r                  (turning right lowers phi_e)

with I' = e integrated only while the channel's last command was not
clipped (conditional integration, the simplest anti-windup).  The gains
suit the paper's vehicle (Table 2) and limits (200 N, 240 N m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from auv_mujoco.base.params import param
from auv_mujoco.controllers.base import Controller, ControllerKernelSpec, ControlOutput, KernelController
from auv_mujoco.controllers.guidance import target_point
from auv_mujoco.controllers.los import los_errors
from auv_mujoco.core.jit import compiled

SIGN = (1.0, -1.0, 1.0)  # tau = SIGN (kp e + ki I) + kd rate, per channel (u, q, r)


@dataclass(frozen=True)
class PidLosParams:
    kp: tuple = param(
        [60.0, 200.0, 200.0], kind="floats", ge=0, length=3, doc="proportional gains (N/m, N m/rad, N m/rad)"
    )
    ki: tuple = param([2.0, 5.0, 5.0], kind="floats", ge=0, length=3, doc="integral gains")
    kd: tuple = param([40.0, 60.0, 60.0], kind="floats", ge=0, length=3, doc="derivative gains (on |p_t'| - u, -q, -r)")
    lookahead: float = param(2.0, ge=0, doc="m ahead of p_h along its tangent")
    rho_d: float = param(2.0, ge=0, doc="the range kept to the target (m): = lookahead puts the vehicle on p_h")


class PidKernel(NamedTuple):
    kp: tuple
    ki: tuple
    kd: tuple
    lookahead: float
    rho_d: float
    dt: float


def pid_kernel(params: PidLosParams, scenario) -> PidKernel:
    return PidKernel(
        tuple(float(x) for x in params.kp),
        tuple(float(x) for x in params.ki),
        tuple(float(x) for x in params.kd),
        float(params.lookahead),
        float(params.rho_d),
        float(scenario.simulation.dt),
    )


DIAGNOSTICS = ("los", "integral")
LOS, INTEGRAL, COMMAND = 3, 6, 9  # offsets in the output vector: target (0), los, integral, command
NONFINITE = 1


@compiled
def pid_los_step(p, state, t, eta, nu, reference, saturated, out):
    """One sample of the PID (the module docstring); ``state[0]`` holds the integrals."""
    target, velocity, speed = target_point(reference, p.lookahead, 0.0)
    los, _, _ = los_errors(eta, nu, target, velocity, -1.0)
    error = (los[0] - p.rho_d, los[1], los[2])
    rate = (speed - nu[0], -nu[3], -nu[4])
    for i in range(3):
        out[i] = target[i]
        out[LOS + i] = los[i]
        if not saturated[i]:
            state[0, i] += p.dt * error[i]
        tau = SIGN[i] * (p.kp[i] * error[i] + p.ki[i] * state[0, i]) + p.kd[i] * rate[i]
        if tau - tau != 0.0:
            return NONFINITE, i
        out[INTEGRAL + i] = state[0, i]
        out[COMMAND + i] = tau
    return 0, 0


def failure_reason(code: int) -> str:
    return "non-finite PID command (the LOS errors are singular where the target is straight above or below)"


class CompiledPidLosController(KernelController):
    """The PID as a compiled kernel: the compiled loop calls :func:`pid_los_step` directly."""

    Params = PidLosParams
    DIAGNOSTICS = DIAGNOSTICS

    def kernel(self) -> ControllerKernelSpec:
        return ControllerKernelSpec(pid_los_step, pid_kernel(self.params, self.scenario), (1, 3), failure_reason)


class PidLosController(Controller):
    """The same PID in plain Python (its own target point and LOS errors): the Python loop runs it."""

    Params = PidLosParams
    DIAGNOSTICS = DIAGNOSTICS

    def __init__(self, params, scenario):
        self.p = pid_kernel(params, scenario)
        self.reset()

    def reset(self):
        self.integral = [0.0, 0.0, 0.0]

    def compute(self, t, eta, nu, reference, saturated):
        p = self.p
        (px, py, pz), (vx, vy, vz) = reference.p, reference.dp
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        target = (px + p.lookahead * (vx / speed), py + p.lookahead * (vy / speed), pz + p.lookahead * (vz / speed))
        x, y, z, theta, psi = eta
        dx, dy, dz = target[0] - x, target[1] - y, target[2] - z
        ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
        xe = dx * cp * ct + dy * sp * ct - dz * st  # e = R^T (p_t - p), R = R_z(psi) R_y(theta)
        ye = -dx * sp + dy * cp
        ze = dx * cp * st + dy * sp * st + dz * ct
        h = math.sqrt(xe * xe + ye * ye)
        los = (math.sqrt(h * h + ze * ze), math.atan2(ze, h), math.atan2(ye, xe))
        error = (los[0] - p.rho_d, los[1], los[2])
        rate = (speed - nu[0], -nu[3], -nu[4])
        command = []
        for i in range(3):
            if not saturated[i]:
                self.integral[i] += p.dt * error[i]
            command.append(SIGN[i] * (p.kp[i] * error[i] + p.ki[i] * self.integral[i]) + p.kd[i] * rate[i])
        if not all(np.isfinite(command)):
            from auv_mujoco.base.errors import SimulationFailure

            raise SimulationFailure("u", failure_reason(1))
        return ControlOutput(tuple(command), (0.0, 0.0, 0.0), (los, tuple(self.integral)), target)
