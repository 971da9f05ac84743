"""The closed loop as MuJoCo's control callback, for a user's own MuJoCo loop.

``install(scenario, model, data)`` registers (``mujoco.set_mjcb_control``)
a callback that runs, inside any loop that calls ``mj_step`` on ``data`` (a
script, ``mujoco.viewer``), what ``simulation.simulate`` runs around the
MuJoCo plant (Fig. 2):

* at each sampling instant t_k = t_0 + k dt: the controller on the state,
  the event trigger (48)-(51), the saturation (6), the uncertainty Delta of
  sample k; the applied torques go to ``data.ctrl`` and are held until the
  next sample (ZOH);
* at every call (every RK4 stage): the hydrodynamic forces of
  ``plants.mujoco_plant.Hydrodynamics`` (exact added mass, damping,
  restoring, omega(t)).

MuJoCo calls the control callback at each RK4 stage: at t, t + h/2, t + h/2,
t + h, then t + h again at the next step's start.  The stage at t + h holds
an intermediate state, so a sample is taken only at a step's first call:
the first call ever, or one at the same time as the call before it (with
the Euler integrators every call is a step's first).

A controller failure (a singular transform, a non-finite value) cannot be
raised through MuJoCo: it is recorded in ``callback.failure``
({time, channel, reason}) and the torques are set to zero from then on.
The callback is global in MuJoCo; ``uninstall()`` restores the previous one.
After resetting ``data`` (time back to 0), call ``callback.reset()``: the
sample clock starts at the data's time when the callback is made or reset.
"""

from __future__ import annotations

import mujoco

from ..base.errors import SimulationFailure
from ..components.plants.mujoco_plant import Hydrodynamics, eta_nu_from_qpos_qvel, qpos_qvel_from_eta_nu
from ..components.uncertainty import UncertaintyStream
from .simulation import component_failure, control_sample, loop_components


class ControlCallback:
    """Sample-and-hold event-triggered saturated H-infinity control plus hydrodynamics."""

    def __init__(self, scenario, model, data, controller=None, trigger=None, record=True):
        self.scenario = scenario
        self.model = model
        self.data = data
        self.hydro = Hydrodynamics(scenario, model, data)
        self.controller, self.trigger = loop_components(scenario, controller, trigger)
        sim = scenario.simulation
        self.dt = sim.dt
        self.limits = scenario.actuators.limits
        self.reference = scenario.reference
        self.uncertainty = UncertaintyStream(scenario.uncertainty.mode, scenario.uncertainty.delta, sim.seed)
        self.record = record
        self.log = []  # per sample: (t, eta, nu, held, applied, fired)
        self.failure = None
        self._eps = 0.25 * model.opt.timestep
        self._rk4 = model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
        self._ctrl = data.ctrl
        self._previous = None
        self.reset()

    def reset(self):
        """Start at the data's current time with fresh controller and trigger states."""
        self.controller.reset()
        self.trigger.reset()
        self.t0 = float(self.data.time)
        self.k = 0
        self.saturated = (False, False, False)
        self._last_time = None
        self.log.clear()
        self.failure = None
        self._ctrl[:] = 0.0

    def _sample(self, data):
        k = self.k
        t = self.t0 + k * self.dt
        eta, nu = eta_nu_from_qpos_qvel(data.qpos.tolist(), data.qvel.tolist())
        ref = self.reference.sample(t)
        _, held, fired, _, applied, self.saturated = control_sample(
            self.controller, self.trigger, self.limits, k, t, eta, nu, ref, self.saturated
        )
        self.hydro.set_period(self.uncertainty.draw(k))
        self._ctrl[:] = applied
        if self.record:
            self.log.append((t, eta, nu, held, applied, fired))
        self.k = k + 1

    def __call__(self, model, data):
        t = data.time
        first = not self._rk4 or self._last_time is None or abs(t - self._last_time) < self._eps
        self._last_time = t
        if first and self.failure is None and t >= self.t0 + self.k * self.dt - self._eps:
            try:
                self._sample(data)
            except SimulationFailure as err:
                self.failure = {"time": self.t0 + self.k * self.dt, "channel": err.channel, "reason": err.reason}
                self._ctrl[:] = 0.0
            except (Exception, SystemExit) as err:  # raised through MuJoCo's C caller it would be lost: named here
                t_k = self.t0 + self.k * self.dt
                self.failure = component_failure(err, self.scenario, t_k, self.controller, self.trigger, None)
                self._ctrl[:] = 0.0
        self.hydro(model, data)

    def install(self):
        self._previous = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(self)
        return self

    def uninstall(self):
        mujoco.set_mjcb_control(self._previous)
        self._previous = None

    def __enter__(self):
        return self.install()

    def __exit__(self, *exc):
        self.uninstall()


def install(scenario, model, data, controller=None, trigger=None, record=True) -> ControlCallback:
    """Create the callback for ``(model, data)`` and register it with MuJoCo.

    ``model`` should come from :func:`auv_mujoco.components.plants.mujoco_plant.load_model`
    (timestep dt / substeps, ranges from the scenario).
    """
    return ControlCallback(scenario, model, data, controller, trigger, record).install()


def initial_data(scenario, model):
    """An MjData at the scenario's initial state (eta, nu of ``[initial]``)."""
    data = mujoco.MjData(model)
    qpos, qvel = qpos_qvel_from_eta_nu(scenario.initial.eta, scenario.initial.nu)
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    return data
