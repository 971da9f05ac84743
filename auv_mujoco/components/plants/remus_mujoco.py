"""The MuJoCo plant for ``vehicle.model = "remus100"``: the free body of
``models/remus100`` moved by MuJoCo's own rigid-body dynamics (RK4), with
REMUS's hydrodynamics applied as forces in the control callback at every
RK4 stage.

Frames: the MJCF world is x north, y west, z up and the MJCF body frame x
forward, y port, z up; both are Fossen's NED and body frames turned 180
degrees about x (F = diag(1, -1, -1)), so R_mj = F R F, p_mj = F p, and the
free joint's qvel = (F R v, F omega) for Fossen's nu = (v, omega).

With Fossen's velocities nu = T(q) qvel, T = blockdiag(R^T F, F), the
analytic model reads (``vehicles.remus100``)

    M_RB nu_r' + M_A nu_r' + C_RB(nu_r) nu_r = F(nu_r)       (F: :func:`body_forces`)

and MuJoCo integrates M_RB nu' + C_RB(nu) nu = f (its own rigid body, the
absolute velocity).  With nu' = nu_r' + nu_c', nu_c' = nu_c x omega + s_z,
the rigid-body terms of the two agree up to M_RB s_z (for a uniform
current M_RB (nu_c x omega) + C_RB(nu) nu = C_RB(nu_r) nu_r, whatever the
parametrisation of C_RB), so the applied body wrench is

    f = F(nu_r) + M_A nu_c' + M_RB s_z + M_A (omega x v, 0),

the last term the rate of T in the added mass's share of the kinetic energy
(T' qvel = (-omega x v, 0)).  The added mass itself goes into the stage's
mass matrix, exactly, as in ``plants.mujoco_plant``: data.M += T^T M_A T,
then ``mj_factorM``.  The rudder, stern planes and propeller are MuJoCo
filter actuators (their state is data.act, clamped to the limits) that
apply no force themselves; the callback reads them.
"""

from __future__ import annotations

import math
from importlib import resources

import mujoco
import numpy as np

from ...base.errors import ScenarioError, SimulationFailure
from ...core.jit import compiled
from ..current import CurrentProcess
from ..vehicles.remus100 import K_TDELTA, K_TN, body_forces, build_model, rotation_zyx
from .base import Plant, PlantState
from .mujoco_check import check_data
from .remus_ode import full_state, view5

HALF_PI = 0.5 * math.pi
ACTUATORS = ("delta_r", "delta_s", "n")


def model_path(name: str = "scene.xml"):
    return resources.files("auv_mujoco.models").joinpath("remus100", name)


def load_model(scenario, name: str = "scene.xml"):
    """The MJCF patched from the scenario: rigid body of [remus100], actuator limits and time constants, timestep."""
    model = mujoco.MjModel.from_xml_path(str(model_path(name)))
    acts = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu))
    if acts != ACTUATORS or model.nv != 6 or model.na != 3:
        raise ScenarioError("models/remus100/remus100.xml", acts, f"one free joint and filter actuators {ACTUATORS}")
    vm = build_model(scenario.remus100, scenario.actuators)
    body = model.body("remus100").id
    model.body_mass[body] = vm.mass
    model.body_inertia[body] = vm.inertia_cg
    rg = scenario.remus100.r_bg
    model.body_ipos[body] = (rg[0], -rg[1], -rg[2])
    model.body_iquat[body] = (1.0, 0.0, 0.0, 0.0)
    a = scenario.actuators
    for i, (limit, tc) in enumerate(
        ((a.fin_limit, vm.c[K_TDELTA]), (a.fin_limit, vm.c[K_TDELTA]), (a.rpm_limit, vm.c[K_TN]))
    ):
        model.actuator_ctrlrange[i] = (-limit, limit)
        model.actuator_actrange[i] = (-limit, limit)
        model.actuator_dynprm[i, 0] = tc if tc > 0 else 1.0  # unused when ideal (the callback reads ctrl)
    sim = scenario.simulation
    model.opt.timestep = sim.dt / sim.substeps
    if model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
        raise ScenarioError("models/remus100/remus100.xml <option integrator>", int(model.opt.integrator), "RK4")
    return model, vm


@compiled
def ned_state(qpos, qvel, act, s):
    """s[:12] = (eta, nu) of Fossen from the free joint's qpos, qvel; s[12:] = act.

    Every sign flip is ``0.0 - x``, never ``-x``: the two differ only for x = +0.0, where ``-x`` is -0.0.
    The analytic plant's zeros are +0.0, and the angle of attack atan2(w_r, u_r) is +pi at w_r = +0.0
    and -pi at w_r = -0.0 when the water comes from astern (u_r < 0): a start at rest in a following
    current (``tests/test_remus100_mujoco.py``)."""
    w, x, y, z = qpos[3], qpos[4], qpos[5], qpos[6]
    # R_mj from the unit quaternion, then R = F R_mj F
    R = np.empty((3, 3))
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 0.0 - 2 * (x * y - w * z)
    R[0, 2] = 0.0 - 2 * (x * z + w * y)
    R[1, 0] = 0.0 - 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 0.0 - 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)
    s[0], s[1], s[2] = qpos[0], 0.0 - qpos[1], 0.0 - qpos[2]
    s[3] = math.atan2(R[2, 1], R[2, 2])
    s[4] = 0.0 - math.asin(min(1.0, max(-1.0, R[2, 0])))
    s[5] = math.atan2(R[1, 0], R[0, 0])
    vn, ve, vd = qvel[0], 0.0 - qvel[1], 0.0 - qvel[2]
    for i in range(3):
        s[6 + i] = R[0, i] * vn + R[1, i] * ve + R[2, i] * vd
    s[9], s[10], s[11] = qvel[3], 0.0 - qvel[4], 0.0 - qvel[5]
    s[12], s[13], s[14] = act[0], act[1], act[2]


@compiled
def hydro_stage(qpos, qvel, act, ctrl, c, mats, cur, profile, M, qfrc, s):
    """One RK4 stage: added mass into M (compressed lower triangle of a 6-dof free body)
    and the body wrench f of the module docstring, as generalized forces, into qfrc."""
    ned_state(qpos, qvel, act, s)
    MRB, MA = mats[0], mats[1]
    F, _, dnu_c, s_z = body_forces(s, ctrl, c, MA, cur, profile[0], profile[1])
    v0, v1, v2 = s[6], s[7], s[8]
    p, q, r = s[9], s[10], s[11]
    wxv = (q * v2 - r * v1, r * v0 - p * v2, p * v1 - q * v0)
    f = np.empty(6)
    for i in range(6):
        acc = F[i]
        for j in range(6):
            acc += MA[i, j] * dnu_c[j] + MRB[i, j] * s_z[j]
        for j in range(3):
            acc += MA[i, j] * wxv[j]
        f[i] = acc
    R = rotation_zyx(s[3], s[4], s[5])
    # qfrc = (F R f_lin, F f_ang)
    for i in range(3):
        world = R[i, 0] * f[0] + R[i, 1] * f[1] + R[i, 2] * f[2]
        qfrc[i] = world if i == 0 else 0.0 - world
    qfrc[3], qfrc[4], qfrc[5] = f[3], 0.0 - f[4], 0.0 - f[5]
    # T^T M_A T: linear block F R A R^T F, angular block F A_ang F, cross blocks F R A_cross F
    T = np.zeros((6, 6))  # T^T = blockdiag(F R, F)
    for i in range(3):
        sign = 1.0 if i == 0 else -1.0
        for j in range(3):
            T[i, j] = sign * R[i, j]
        T[3 + i, 3 + i] = sign
    add = T @ MA @ T.T
    k = 0
    for i in range(6):
        for j in range(i + 1):
            M[k] += add[i, j]
            k += 1


class Hydrodynamics:
    """MuJoCo control callback: ``hydro(model, data)`` at every RK4 stage."""

    def __init__(self, plant):
        self.plant = plant
        d = plant.data
        self._qpos, self._qvel, self._act, self._ctrl = d.qpos, d.qvel, d.act, d.ctrl
        self._M, self._qfrc = d.M, d.qfrc_applied
        self._s = np.zeros(15)

    def __call__(self, model, data):
        p = self.plant
        hydro_stage(
            self._qpos,
            self._qvel,
            self._act,
            self._ctrl,
            p.c,
            p.mats,
            p.current.ned,
            p.current.profile,
            self._M,
            self._qfrc,
            self._s,
        )
        mujoco.mj_factorM(model, data)


class RemusMujocoPlant(Plant):
    """REMUS 100 on MuJoCo behind the :class:`Plant` interface; ``advance(cmd, delta)``."""

    inputs = ACTUATORS

    def __init__(self, scenario, xp=None):
        self.scenario = scenario
        self.dt = scenario.simulation.dt
        self.substeps = scenario.simulation.substeps
        self.model, vm = load_model(scenario)
        self.c = vm.c
        self.mats = vm.mats
        self.data = mujoco.MjData(self.model)
        self.current = CurrentProcess(scenario.current, self.dt, scenario.simulation.seed)
        self.hydro = Hydrodynamics(self)
        self._warnings = self.data.warning.number
        self._messages = []
        self._s = np.zeros(15)
        self._t0 = 0.0
        self._k = 0
        self._state = None

    def reset(self, eta, nu, t=0.0, actuators=None):
        actuators = self.scenario.initial.actuators if actuators is None else actuators
        s = full_state(self.scenario, eta, nu, actuators)
        data = self.data
        mujoco.mj_resetData(self.model, data)
        R = np.array(rotation_zyx(s[3], s[4], s[5]))
        Fm = np.diag([1.0, -1.0, -1.0])
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (Fm @ R @ Fm).flatten())
        data.qpos[:3] = Fm @ s[:3]
        data.qpos[3:] = quat
        data.qvel[:3] = Fm @ R @ s[6:9]
        data.qvel[3:] = Fm @ s[9:12]
        data.act[:] = s[12:15]
        data.ctrl[:] = s[12:15]
        data.time = t
        self._t0, self._k = t, 0
        self.current.reset()
        self._s = s
        self._state = None
        self._messages.clear()
        return self.state

    @property
    def state(self):
        if self._state is None:
            s = self._s.tolist()
            eta, nu = view5(s)
            self._state = PlantState(self._t0 + self._k * self.dt, eta, nu, tuple(s))
        return self._state

    def advance(self, cmd, delta=None):
        model, data = self.model, self.data
        data.ctrl[:] = cmd
        data.time = self._t0 + self._k * self.dt
        previous, previous_warning = mujoco.get_mjcb_control(), mujoco.get_mju_user_warning()
        mujoco.set_mjcb_control(self.hydro)
        mujoco.set_mju_user_warning(self._messages.append)
        try:
            for _ in range(self.substeps):
                mujoco.mj_step(model, data)
        except (ArithmeticError, ValueError) as err:
            raise SimulationFailure(
                "plant", f"hydrodynamics at t = {data.time:.6g} s: {type(err).__name__}: {err}"
            ) from err
        finally:
            mujoco.set_mjcb_control(previous)
            mujoco.set_mju_user_warning(previous_warning)
        self._k += 1
        self.current.step()
        if self._warnings.any():
            check_data_free(data, self._warnings, self._messages)
        act = data.act if self.c[K_TDELTA] > 0 and self.c[K_TN] > 0 else self._ideal_act(data)
        phi, psi = self._s[3], self._s[5]
        ned_state(data.qpos, data.qvel, act, self._s)
        # continuous roll and yaw (the quaternion's Euler angles wrap at +-pi; the analytic plant's do not)
        self._s[3] = phi + (self._s[3] - phi + math.pi) % (2 * math.pi) - math.pi
        self._s[5] = psi + (self._s[5] - psi + math.pi) % (2 * math.pi) - math.pi
        s = self._s.tolist()
        total = sum(s)
        if total - total != 0.0:
            raise SimulationFailure("plant", f"non-finite (diverged) state {s}")
        if not abs(s[4]) < HALF_PI:
            raise SimulationFailure("plant", f"pitch theta = {s[4]:.4f} rad reached +-pi/2 (Euler angles singular)")
        eta, nu = view5(s)
        self._state = PlantState(self._t0 + self._k * self.dt, eta, nu, tuple(s))
        return self._state

    def _ideal_act(self, data):
        """The acting values: the state of a lagged actuator, the clipped command of an ideal one."""
        lo, hi = self.model.actuator_ctrlrange[:, 0], self.model.actuator_ctrlrange[:, 1]
        clipped = np.clip(data.ctrl, lo, hi)
        act = np.array(data.act)
        if self.c[K_TDELTA] <= 0:
            act[:2] = clipped[:2]
        if self.c[K_TN] <= 0:
            act[2] = clipped[2]
        return act

    def close(self):
        self.hydro = None


def check_data_free(data, warnings, messages=()):
    if warnings.any():
        check_data(data, warnings, messages)
