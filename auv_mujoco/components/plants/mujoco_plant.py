"""The MuJoCo plant: the MJCF rigid body of ``models/auv`` with the paper's
hydrodynamics applied as forces, integrated by MuJoCo's RK4.

Joints (``models/auv/README.md``) make ``qpos = (x, y, z, psi, theta)`` and
``qvel`` the paper's NED values; roll is held at 0 (Remark 1), so the body
rates are p = -r tan(theta), q = theta', r = psi' cos(theta): MuJoCo's rigid
body is Fossen's 6-DOF model constrained to roll 0, which is the analytic
plant's ``plant.model = "roll-constrained"`` (``vehicle.roll_constrained_
dynamics``) and equals Eq. (5) in the horizontal plane (theta = 0) and in
the vertical plane (r = v = 0, no yaw moment).

Table 2's m_jj are totals.  MuJoCo carries the rigid body of the MJCF (a
15 kg ellipsoid of sea water); the rest, A = m_jj (1 + Dm_j) - M_RB (and
m44 - I_xx in roll), is added mass, applied with linear damping D, the
restoring moment rho g Delta GM_L sin(theta), the disturbance omega(t) and
the uncertainty Delta of Eq. (8), in the control callback that MuJoCo calls
at every RK4 stage (compiled: ``plants.mujoco_kernel``; the same blocks
behind a Python callback: ``Hydrodynamics``):

* added mass, exactly, not lagged: the callback adds J^T A J to the stage's
  mass matrix ``data.M`` and re-factorises it (``mj_factorM``), so MuJoCo's
  own solve gives (M_RB(q) + M_A(q)) q'' = f within the stage.  Using the
  previous step's acceleration instead diverges once A exceeds M_RB (the
  default has A / M_RB up to 140 in roll and 20 in pitch);
* the velocity terms of the added mass, -J^T (A J' q' + C_A(nu) nu)
  (Fossen 2021, Eq. 6.43: Kirchhoff's equations; J' q' the rate of J),
  with D, omega(t) at the stage's time and the restoring moment, go to
  ``qfrc_applied`` as J^T (body wrench).

The torques are MuJoCo actuators (``tau_u`` at the thruster site, ``tau_q``,
``tau_r`` at the CG), held over the period.  A MuJoCo warning, a non-finite
state or |theta| >= pi/2 raises ``SimulationFailure("plant", ...)``.
"""

from __future__ import annotations

import math
from importlib import resources

import mujoco
import numpy as np

from ...base.errors import ScenarioError
from ...core.disturbance import MODELS as DISTURBANCE_MODELS
from . import mujoco_kernel as mk
from .base import Plant, PlantState
from .mujoco_check import check_data
from .mujoco_kernel import Stepper
from .remus_mujoco import RemusMujocoPlant

HALF_PI = 0.5 * math.pi
JOINTS = ("x", "y", "z", "yaw", "pitch")
ACTUATORS = ("tau_u", "tau_q", "tau_r")


def model_path(name: str = "scene.xml"):
    """Path of an installed MJCF file of ``models/auv`` (``scene.xml`` or ``auv.xml``)."""
    return resources.files("auv_mujoco.models").joinpath("auv", name)


def load_model(scenario=None, name: str = "scene.xml") -> mujoco.MjModel:
    """The MJCF model patched from ``scenario``: timestep dt / substeps and the
    actuator ranges +-actuators.limits (the rigid body is the MJCF's own)."""
    model = mujoco.MjModel.from_xml_path(str(model_path(name)))
    check_layout(model)
    if scenario is not None:
        sim = scenario.simulation
        model.opt.timestep = sim.dt / sim.substeps
        for i, limit in enumerate(scenario.actuators.limits):
            model.actuator_ctrlrange[i] = (-limit, limit)
    return model


def check_layout(model) -> None:
    """The joint chain and the dense lower-triangular mass-matrix layout that
    ``Hydrodynamics`` writes into (a clear error if the MJCF was edited)."""
    names = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(model.njnt))
    if names != JOINTS or model.nv != 5:
        raise ScenarioError("models/auv/auv.xml", names, f"joints {JOINTS} in this order, one dof each")
    acts = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu))
    if acts != ACTUATORS:
        raise ScenarioError("models/auv/auv.xml", acts, f"actuators {ACTUATORS} in this order")
    dense = [j for i in range(5) for j in range(i + 1)]
    if list(model.M_colind) != dense or list(model.M_rowadr) != [0, 1, 3, 6, 10]:
        raise ScenarioError(
            "models/auv/auv.xml", list(model.M_colind), "a single body carrying all five joints (dense 5x5 mass matrix)"
        )
    if model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
        raise ScenarioError(
            "models/auv/auv.xml <option integrator>",
            int(model.opt.integrator),
            'integrator="RK4" (the analytic plant is RK4; callbacks act at every stage)',
        )


def rigid_body(model) -> tuple:
    """(mass, (I_xx, I_yy, I_zz)) of body ``auv`` at its CG."""
    body = model.body("auv").id
    return float(model.body_mass[body]), tuple(float(x) for x in model.body_inertia[body])


def rigid_totals(model) -> tuple:
    """Rigid-body share of (m11, m22, m33, m44, m55, m66)."""
    mass, (ixx, iyy, izz) = rigid_body(model)
    return (mass, mass, mass, ixx, iyy, izz)


def eta_nu_from_qpos_qvel(qpos, qvel):
    """(eta, nu) in the paper's order from qpos = (x, y, z, psi, theta), qvel = its rate."""
    x, y, z, psi, th = qpos
    xd, yd, zd, psid, thd = qvel
    cp, sp, ct, st = math.cos(psi), math.sin(psi), math.cos(th), math.sin(th)
    a = cp * xd + sp * yd
    u = ct * a - st * zd
    v = -sp * xd + cp * yd
    w = st * a + ct * zd
    return (x, y, z, th, psi), (u, v, w, thd, psid * ct)


def qpos_qvel_from_eta_nu(eta, nu):
    """Inverse of :func:`eta_nu_from_qpos_qvel` (Eq. 4: p' = R nu_1, psi' = r / cos(theta))."""
    x, y, z, th, psi = eta
    u, v, w, q, r = nu
    cp, sp, ct, st = math.cos(psi), math.sin(psi), math.cos(th), math.sin(th)
    xd = u * cp * ct + w * st * cp - v * sp
    yd = u * sp * ct + w * st * sp + v * cp
    zd = -u * st + w * ct
    return (x, y, z, psi, th), (xd, yd, zd, r / ct, q)


class Hydrodynamics:
    """MuJoCo control callback applying added mass, D, restoring, omega(t), in Python.

    The physics is the compiled blocks of ``plants.mujoco_kernel``
    (``add_added_mass``, ``mj_factorM``, ``hydrodynamic_forces``), called
    from a Python callback: for a user's own loop (``auv_mujoco.engine.mjcb``),
    where a Python callback is what MuJoCo's binding calls.  The plant and
    the compiled closed loop use the compiled callback instead.  Parameters
    of the current sampling period are set by :meth:`set_period` (effective
    m, d, G of Eq. (8) for that period's Delta).  It is bound to one ``data``.
    """

    def __init__(self, scenario, model, data):
        self.model = model
        self.data = data
        self.rigid = rigid_totals(model)
        self.m_nominal = tuple(float(x) for x in scenario.vehicle.m)
        self.d_nominal = tuple(float(x) for x in scenario.vehicle.d)
        self.restoring = float(scenario.vehicle.restoring)
        self.m44 = float(scenario.plant.m44)
        self.hp = np.zeros(mk.HP_WIDTH)
        self.hp[mk.DIST_MODEL] = DISTURBANCE_MODELS[scenario.disturbance.model]
        self.hp[mk.DIST_SCALE] = float(scenario.disturbance.scale)
        self.hp[mk.DIST_PHASE] = float(scenario.disturbance.phase)
        self._mk = mk
        # Cached views: an attribute access on MjData builds a new array each time.
        self._qpos = data.qpos
        self._qvel = data.qvel
        self._M = data.M
        self._qfrc = data.qfrc_applied
        self._delta = None
        self.set_period((0.0,) * 11)

    def set_period(self, delta):
        """Added mass, damping and restoring of a period with uncertainty ``delta``."""
        if delta is self._delta:  # constant uncertainty hands over the same tuple every sample
            return
        self._delta = delta
        self._mk.set_period(
            self.hp,
            self.m_nominal,
            self.d_nominal,
            self.restoring,
            self.m44,
            tuple(float(x) for x in self.rigid),
            tuple(float(x) for x in delta),
        )

    @property
    def added(self):
        """Added mass (a1, ..., a6) of the current period."""
        hp, mk = self.hp, self._mk
        a2 = hp[mk.A2]
        return (hp[mk.A12] + a2, a2, a2 - hp[mk.A23], hp[mk.A4], hp[mk.A5], hp[mk.A6])

    def __call__(self, model, data):
        self._mk.add_added_mass(self.hp, self._qpos, self._M)
        mujoco.mj_factorM(model, data)
        self._mk.hydrodynamic_forces(self.hp, self._qpos, self._qvel, float(data.time), self._qfrc)


class MujocoPlant(Plant):
    """The MJCF AUV behind the :class:`Plant` interface (same constructor and
    methods as :class:`~auv_mujoco.components.plants.ode.AnalyticPlant`)."""

    def __new__(cls, scenario):
        if scenario.vehicle_model == "remus100":  # the free body of models/remus100
            return RemusMujocoPlant(scenario)
        return super().__new__(cls)

    @classmethod
    def compiled_loop(cls, scenario) -> str | None:
        """``mj_step`` from the compiled loop for the paper vehicle; REMUS 100's free body has no compiled
        loop yet."""
        return None if scenario.vehicle_model == "remus100" else "mujoco-5dof"

    @classmethod
    def capture_hull(cls, scenario) -> str | None:
        """``"roll-constrained"`` for the paper vehicle in calm water: the MJCF hull is Fossen's rigid body held
        at roll 0, which the analytic roll-constrained model integrates to 1e-13 m (``auv-track crossval``), so
        the capture plans on it.  Eq. (5), the plans' hull before, parts from this one by 0.08-0.24 m in closed
        loop; plans solved on it failed the envelope here (docs/diagnosis.md, mode 23).  None for REMUS 100 and
        a current."""
        if scenario.vehicle_model == "remus100" or scenario.current.active:
            return None
        return "roll-constrained"

    def __init__(self, scenario):
        if scenario.current.active:
            raise ScenarioError(
                "current.speed",
                scenario.current.speed,
                "0 on the paper vehicle's MuJoCo plant (the analytic plant and both REMUS 100 plants take a current)",
            )
        self.scenario = scenario
        self.dt = scenario.simulation.dt
        self.substeps = scenario.simulation.substeps
        self.model = load_model(scenario)
        self.data = mujoco.MjData(self.model)
        self.stepper = Stepper(scenario, self.model, self.data, rigid_totals(self.model))
        self._ctrl = self.data.ctrl
        self._qpos = self.data.qpos
        self._qvel = self.data.qvel
        self._warnings = self.data.warning.number
        self._no_warnings = bytes(self._warnings.nbytes)
        self._messages = []
        self._t0 = 0.0
        self._state = None
        self._k = 0

    def reset(self, eta, nu, t=0.0):
        data = self.data
        mujoco.mj_resetData(self.model, data)
        qpos, qvel = qpos_qvel_from_eta_nu(eta, nu)
        data.qpos[:] = qpos
        data.qvel[:] = qvel
        data.time = t
        self._t0 = t
        self._k = 0
        self._state = None
        self._messages.clear()
        return self.state

    @property
    def state(self):
        if self._state is None:
            eta, nu = eta_nu_from_qpos_qvel(self._qpos.tolist(), self._qvel.tolist())
            self._state = PlantState(self._t0 + self._k * self.dt, eta, nu)
        return self._state

    def hooks(self):
        """The compiled hydrodynamics as MuJoCo's control callback, and a warning hook that
        keeps MuJoCo's text for the failure (and writes no MUJOCO_LOG.TXT in the cwd), for a
        ``with`` block; both hooks are process-global in MuJoCo and restored after."""
        return _Hooks(self)

    def advance(self, tau, delta):
        model, data = self.model, self.data
        self.stepper.set_period(delta)
        self._ctrl[:] = tau
        # Time from the sample count (as the analytic plant): no drift over 40000 samples.
        data.time = self._t0 + self._k * self.dt
        with self.hooks():
            for _ in range(self.substeps):
                mujoco.mj_step(model, data)
        self._k += 1
        self._state = None
        if self._warnings.tobytes() != self._no_warnings:
            check_data(data, self._warnings, self._messages)
        qpos, qvel = self._qpos.tolist(), self._qvel.tolist()
        for value in qpos + qvel:
            if value - value != 0.0:  # inf or nan
                check_data(data, self._warnings)
        if not abs(qpos[4]) < HALF_PI:
            check_data(data, self._warnings)
        eta, nu = eta_nu_from_qpos_qvel(qpos, qvel)
        self._state = PlantState(self._t0 + self._k * self.dt, eta, nu)
        return self._state

    def close(self):
        self.stepper = None


class _Hooks:
    def __init__(self, plant):
        self.plant = plant

    def __enter__(self):
        self.previous = mujoco.get_mjcb_control(), mujoco.get_mju_user_warning()
        self.plant.stepper.activate()
        mujoco.set_mjcb_control(self.plant.stepper.callback.ctypes)
        mujoco.set_mju_user_warning(self.plant._messages.append)
        return self

    def __exit__(self, *exc):
        mujoco.set_mjcb_control(self.previous[0])
        mujoco.set_mju_user_warning(self.previous[1])
