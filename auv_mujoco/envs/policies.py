"""Train-free baseline policies for the Gymnasium environments.

A policy is called as ``action = policy(observation, info)`` once per step,
with the ``info`` of the ``reset`` or ``step`` that produced the
observation; ``info["step"] == 0`` starts a new episode.

* :class:`PaperPolicy` -- the paper's event-triggered, saturated
  H-infinity controller of the scenario (controller, trigger and saturation
  of ``simulation.control_sample``, the same code as ``auv-track run``),
  reading the raw state from ``info``.  Driving an environment with it
  reproduces ``auv-track run`` of the same scenario and start.
* :class:`PDPolicy` -- a proportional-derivative law on the observation
  alone: surge on the range error, pitch and yaw torques on the LOS angles.
"""

from __future__ import annotations

import numpy as np


class PaperPolicy:
    """The scenario's controller and trigger as a policy (normalised held, saturated torques)."""

    def __init__(self, scenario):
        from ..base.errors import ScenarioError
        from ..engine.simulation import make_controller, make_trigger

        base = getattr(scenario, "unwrapped", scenario)
        # the controller's filters and trigger advance one sampling period a call: a step of several would be
        # another, slower loop than the paper's, silently
        if getattr(base, "frame_skip", 1) != 1:
            raise ScenarioError("frame_skip", base.frame_skip, "1 for PaperPolicy (the paper's loop samples every dt)")
        self.scenario = getattr(base, "scenario", base)
        self.controller = make_controller(self.scenario)
        self.trigger = make_trigger(self.scenario)
        self.limits = tuple(float(x) for x in self.scenario.actuators.limits)
        self.reset()

    def reset(self):
        self.controller.reset()
        self.trigger.reset()
        self.saturated = (False, False, False)
        self.failure = None

    def __call__(self, observation, info) -> np.ndarray:
        from ..base.errors import SimulationFailure
        from ..engine.simulation import control_sample

        k = int(info["step"])
        if k == 0:
            self.reset()
        if self.failure is not None:
            return np.zeros(3)
        ref = self.scenario.reference.sample(k * self.scenario.simulation.dt)
        try:
            _, _, _, _, applied, self.saturated = control_sample(
                self.controller,
                self.trigger,
                self.limits,
                k,
                k * self.scenario.simulation.dt,
                info["eta"],
                info["nu"],
                ref,
                self.saturated,
            )
        except SimulationFailure as err:  # as auv-track run: the controller stops; the torques go to 0
            self.failure = {"time": k * self.scenario.simulation.dt, "channel": err.channel, "reason": err.reason}
            return np.zeros(3)
        from .tracking import TorqueAction

        return TorqueAction(applied, self.limits)  # the normalised torques, carrying the exact ones


class PDPolicy:
    """a = clip(s (K_p e + K_d e')) per channel on the observation's LOS errors.

    e = delta (the range error for surge, the LOS pitch and yaw angles for
    tau_q and tau_r); e' is its backward difference over one step (frame_skip
    sampling periods).  The
    signs s = -sign(L) make each channel a damped second-order loop near the
    desired attitude, where the input gains of (13)-(16) are L_u = +-1 (the
    LOS convention; +1 for the along-track error), L_q = 1, L_r = -1.  Gains are per unit of normalised
    action: the defaults give damping ratios of about 0.6-0.7 with Table 2's
    inertias and Section V's limits.
    """

    def __init__(self, env, kp=(1.0, 2.0, 2.0), kd=(0.5, 0.5, 0.5)):
        base = env.unwrapped
        self.kp = np.asarray(kp, float)
        self.kd = np.asarray(kd, float)
        self.dt = float(base.dt) * getattr(base, "frame_skip", 1)  # the time between two observations
        # surge: along-track guidance regulates s with input gain +1 (heading along the path);
        # the pursuit's rho_e has L_u = +-1 by the LOS convention
        surge = -1.0 if base.observer.along_track else -base.observer.sign
        self.signs = np.array([surge, -1.0, 1.0])
        self._previous = None

    def __call__(self, observation, info) -> np.ndarray:
        e = np.asarray(observation[:3], float)
        if int(info["step"]) == 0 or self._previous is None:
            self._previous = e
        rate = (e - self._previous) / self.dt
        self._previous = e
        return np.clip(self.signs * (self.kp * e + self.kd * rate), -1.0, 1.0)
