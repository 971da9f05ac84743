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
at every RK4 stage (``Hydrodynamics``):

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

from ..disturbance import MODELS as DISTURBANCE_MODELS
from ..disturbance import disturbance
from ..errors import ScenarioError, SimulationFailure
from ..vehicle import effective_parameters
from .base import Plant, PlantState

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
        raise ScenarioError("models/auv/auv.xml", list(model.M_colind),
                            "a single body carrying all five joints (dense 5x5 mass matrix)")
    if model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
        raise ScenarioError("models/auv/auv.xml <option integrator>", int(model.opt.integrator),
                            'integrator="RK4" (the analytic plant is RK4; callbacks act at every stage)')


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
    """MuJoCo control callback applying added mass, D, restoring, omega(t).

    Parameters of the current sampling period are set by :meth:`set_period`
    (effective m, d, G of Eq. (8) for that period's Delta).  Call it as
    ``hydro(model, data)`` at every stage (MuJoCo does when it is installed
    with ``mujoco.set_mjcb_control``); it is bound to one ``data``.
    """

    def __init__(self, scenario, model, data):
        self.model = model
        self.data = data
        self.rigid = rigid_totals(model)
        self.m_nominal = scenario.vehicle.m
        self.d_nominal = scenario.vehicle.d
        self.restoring = scenario.vehicle.restoring
        self.m44 = scenario.plant.m44
        self._disturbance = DISTURBANCE_MODELS[scenario.disturbance.model]
        self._scale = float(scenario.disturbance.scale)
        self._phase = float(scenario.disturbance.phase)
        # Cached views: an attribute access on MjData builds a new array each time.
        self._qpos = data.qpos
        self._qvel = data.qvel
        self._M = data.M
        self._qfrc = data.qfrc_applied
        self._cache_t = None
        self._cache_omega = None
        self._delta = None
        self.set_period((0.0,) * 11)

    def set_period(self, delta):
        """Added mass, damping and restoring of a period with uncertainty ``delta``."""
        if delta is self._delta:  # constant uncertainty hands over the same tuple every sample
            return
        self._delta = delta
        m, d, G = effective_parameters(self.m_nominal, self.d_nominal, self.restoring, delta)
        rb = self.rigid
        self.added = a = (m[0] - rb[0], m[1] - rb[1], m[2] - rb[2], self.m44 - rb[3], m[3] - rb[4], m[4] - rb[5])
        # a1 - a2, a1 - a3, a2 - a3, a2, a4, a5, a6: what the per-stage terms use
        self._added_terms = (a[0] - a[1], a[0] - a[2], a[1] - a[2], a[1], a[3], a[4], a[5])
        self.damping = d
        self.G = G

    def __call__(self, model, data):
        x, y, z, psi, th = self._qpos.tolist()
        xd, yd, zd, psid, thd = self._qvel.tolist()
        cp = math.cos(psi)
        sp = math.sin(psi)
        ct = math.cos(th)
        st = math.sin(th)
        # body-frame velocities (NED body axes); R's columns
        # e_u = (cp ct, sp ct, -st), e_v = (-sp, cp, 0), e_w = (cp st, sp st, ct)
        eu0, eu1 = cp * ct, sp * ct
        ew0, ew1 = cp * st, sp * st
        u = eu0 * xd + eu1 * yd - st * zd
        v = -sp * xd + cp * yd
        w = ew0 * xd + ew1 * yd + ct * zd
        p = -st * psid
        r = ct * psid
        a12, a13, a23, a2, a4, a5, a6 = self._added_terms
        # J^T A J into the stage's mass matrix (dense lower triangle, row-major):
        # R diag(a1, a2, a3) R^T = a2 I + (a1 - a2) e_u e_u^T + (a3 - a2) e_w e_w^T,
        # and diag(a4 sin^2 + a6 cos^2, a5) for (psi, theta); no cross block (J is block diagonal).
        a32 = -a23
        ku0, ku1, ku2 = a12 * eu0, a12 * eu1, -a12 * st
        kw0, kw1, kw2 = a32 * ew0, a32 * ew1, a32 * ct
        M = self._M
        M[0] += a2 + ku0 * eu0 + kw0 * ew0
        M[1] += ku1 * eu0 + kw1 * ew0
        M[2] += a2 + ku1 * eu1 + kw1 * ew1
        M[3] += ku2 * eu0 + kw2 * ew0
        M[4] += ku2 * eu1 + kw2 * ew1
        M[5] += a2 - ku2 * st + kw2 * ct
        M[9] += a4 * st * st + a6 * ct * ct
        M[14] += a5
        mujoco.mj_factorM(model, data)
        # body wrench: disturbance and damping minus the added mass's A J'q' + C_A(nu) nu,
        # which for diagonal A leaves only differences of the a_j in the force lines
        t = data.time
        if t == self._cache_t:
            wu, wv, ww, wq, wr = self._cache_omega
        else:
            om = disturbance(self._disturbance, t, self._scale, self._phase)
            self._cache_t, self._cache_omega = t, om
            wu, wv, ww, wq, wr = om
        d1, d2, d3, d5, d6 = self.damping
        q = thd
        fx = wu - d1 * u - a12 * v * r + a13 * w * q
        fy = wv - d2 * v - a23 * w * p - a12 * u * r
        fz = ww - d3 * w + a13 * u * q - a23 * v * p
        rate = thd * psid
        mk = a4 * ct * rate - (a6 - a5) * q * r + a23 * v * w
        mm = wq - d5 * q - self.G * st - (a4 - a6) * r * p - a13 * w * u
        mn = wr - d6 * r + a6 * st * rate - (a5 - a4) * p * q + a12 * u * v
        # generalized forces J^T (wrench): slides take R f, yaw -s K + c N, pitch M
        self._qfrc[:] = (eu0 * fx - sp * fy + ew0 * fz,
                         eu1 * fx + cp * fy + ew1 * fz,
                         -st * fx + ct * fz,
                         -st * mk + ct * mn,
                         mm)


class MujocoPlant(Plant):
    """The MJCF AUV behind the :class:`Plant` interface (same constructor and
    methods as :class:`~auv_mujoco.plants.ode.AnalyticPlant`)."""

    def __init__(self, scenario):
        self.scenario = scenario
        self.dt = scenario.simulation.dt
        self.substeps = scenario.simulation.substeps
        self.model = load_model(scenario)
        self.data = mujoco.MjData(self.model)
        self.hydro = Hydrodynamics(scenario, self.model, self.data)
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

    def advance(self, tau, delta):
        model, data = self.model, self.data
        self.hydro.set_period(delta)
        self._ctrl[:] = tau
        # Time from the sample count (as the analytic plant): no drift over 40000 samples.
        data.time = self._t0 + self._k * self.dt
        # Both hooks are process-global in MuJoCo: set for this step, restored after.
        # The warning hook keeps MuJoCo's text for the failure (and no MUJOCO_LOG.TXT in the cwd).
        previous, previous_warning = mujoco.get_mjcb_control(), mujoco.get_mju_user_warning()
        mujoco.set_mjcb_control(self.hydro)
        mujoco.set_mju_user_warning(self._messages.append)
        try:
            for _ in range(self.substeps):
                mujoco.mj_step(model, data)
        except (ArithmeticError, ValueError) as err:  # raised by the callback, passed on by mj_step
            raise SimulationFailure("plant", f"hydrodynamics at t = {data.time:.6g} s: "
                                             f"{type(err).__name__}: {err}") from err
        finally:
            mujoco.set_mjcb_control(previous)
            mujoco.set_mju_user_warning(previous_warning)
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
        self.hydro = None


def check_data(data, warnings, messages=()) -> None:
    """SimulationFailure on a MuJoCo warning, a non-finite state or |theta| >= pi/2."""
    if warnings.any():
        info = data.warning.lastinfo
        names = [f"{mujoco.mjtWarning(i).name} (index {info[i]})" for i in range(len(warnings)) if warnings[i]]
        text = f": {' '.join(m.strip() for m in messages)}" if messages else ""
        raise SimulationFailure("plant", "MuJoCo warning " + ", ".join(names) + text)
    s = data.qpos.tolist() + data.qvel.tolist()
    for value in s:
        if value - value != 0.0:  # inf or nan
            raise SimulationFailure("plant", f"non-finite state qpos, qvel = {s}")
    if not abs(s[4]) < HALF_PI:
        raise SimulationFailure("plant", f"pitch theta = {s[4]:.4f} rad reached +-pi/2 (Assumption 4)")
