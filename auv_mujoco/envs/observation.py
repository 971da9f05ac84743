"""What a Gymnasium agent sees and is paid: observation, reward and termination.

One step is ``frame_skip`` sampling periods dt (1 by default), the action held
over them; a step's reward is the sum of its periods' rewards.  At sample k
(t = k dt) of an episode:

observation (17 floats, ``OBSERVATION_NAMES``)
    * ``delta`` (3): the LOS errors the paper's controller regulates,
      delta = (rho_e - rho_d, theta_e, phi_e), Eqs (10)-(16), towards the
      target point of the scenario controller's guidance (``lookahead``,
      ``los_sign``, ``range_reference``, ``guidance``; with the paper's
      reading, p_h itself and rho_d = 0; with along-track guidance, the
      first entry is the along-track error s); a speed-scheduled lookahead
      is left out (it reads the paper controller's own surge command);
    * ``bound`` (3): the prescribed-performance bound varpi of Eq. (23) for
      u, q, r, its transient from delta(0) (``bound_init``) plus
      lambda4 rho_inf, *without* the self-adjusting widening W (W is driven
      by the paper controller's own virtual-control error, which another
      agent does not have);
    * ``nu`` (5): u, v, w (m/s), q, r (rad/s);
    * ``position_error`` (3): p - p_h (m, NED);
    * ``attitude`` (3): theta, sin psi, cos psi (psi itself grows without bound).

reward (``RewardParams``; every weight configurable, 0 switches a term off)
    r_k = -dt (w_d |p - p_h| + sum_i w_e,i |delta_i| + w_u sum_i a_i^2) - w_tx n_tx [- w_f on failure]

    with a the normalised action in [-1, 1]^3 and n_tx the number of channels
    whose action differs from the previous step's (a transmission of the
    event-triggered loop; the first step transmits all three).  The dt
    factor makes an episode's return an integral over time, the same for
    any sampling period; a transmission is an event and is paid per event.

termination and truncation
    * terminated: the plant failed (non-finite state, pitch reaching
      +-pi/2 -- Assumption 4 -- or a MuJoCo warning), or, with
      ``terminate_outside_bound = true``, some |delta_i| >= varpi_i (where
      the paper's transform (24) is singular);
    * truncated: the episode reached ``simulation.duration`` (n_steps steps).

Everything that depends only on the sample index (p_h and its derivatives,
L(t)) is tabulated once per scenario.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..base.errors import ScenarioError
from ..base.params import from_table, param

OBSERVATION_NAMES = (
    "delta.u",
    "delta.q",
    "delta.r",
    "bound.u",
    "bound.q",
    "bound.r",
    "nu.u",
    "nu.v",
    "nu.w",
    "nu.q",
    "nu.r",
    "position_error.x",
    "position_error.y",
    "position_error.z",
    "theta",
    "sin_psi",
    "cos_psi",
)
OBS_SIZE = len(OBSERVATION_NAMES)


@dataclass(frozen=True)
class RewardParams:
    """Weights of the reward and the termination switch (``gymnasium.make(..., reward={...})``)."""

    distance: float = param(1.0, ge=0, doc="w_d (1/m/s): weight of |p - p_h|, integrated over time")
    error: tuple = param(
        [0.0, 0.0, 0.0],
        kind="floats",
        length=3,
        ge=0,
        doc="w_e (per unit per s): weights of |delta_u|, |delta_q|, |delta_r|, integrated",
    )
    effort: float = param(0.01, ge=0, doc="w_u (1/s): weight of the squared normalised torques, integrated")
    transmission: float = param(
        0.0001,
        ge=0,
        doc="w_tx: cost of one channel's transmission (a changed action); "
        "0.0001 makes 130 transmissions per channel cost ~0.04, about 1 % of "
        "the paper policy's distance term",
    )
    failure: float = param(
        1000.0,
        ge=0,
        doc="cost paid once when the episode terminates on a failure; more than the "
        "distance term of 20 m off p_h for 40 s, so that ending early never pays",
    )
    terminate_outside_bound: bool = param(False, kind="bool", doc="end the episode when some |delta_i| >= varpi_i")

    def check(self, prefix):
        pass


def effort_reward(rp: RewardParams, dt, a0, a1, a2, n_tx):
    """-dt w_u |a|^2 - w_tx n_tx of one sample: floats (the single env) or arrays over the sub-environments
    (the vector env), computed in the same order, so that the two agree bit for bit."""
    return -dt * rp.effort * ((a0 * a0 + a1 * a1) + a2 * a2) - rp.transmission * n_tx


def tracking_cost(rp: RewardParams, dt, distance, d0, d1, d2):
    """dt (w_d |p - p_h| + sum_i w_e,i |delta_i|) of one sample (floats or arrays, one order: see ``effort_reward``)."""
    w = rp.error
    return dt * (rp.distance * distance + ((w[0] * abs(d0) + w[1] * abs(d1)) + w[2] * abs(d2)))


def reward_params(table) -> RewardParams:
    if isinstance(table, RewardParams):
        return table
    if table is not None and not isinstance(table, dict):
        raise ScenarioError("reward", table, "a table of reward weights, e.g. {'distance': 1.0}")
    return from_table(RewardParams, table, "reward")


def _controller_param(scenario, name):
    """A guidance / bound parameter of the scenario's controller (``name`` dotted into its nested
    tables: ``guidance.rho_d``), or the paper's default."""
    from ..controllers.paper import PaperParams

    value = scenario.controller.params
    for part in name.split("."):
        value = getattr(value, part, None)
    if value is not None:
        return value
    value = PaperParams()
    for part in name.split("."):
        value = getattr(value, part)
    return value


class Observer:
    """The LOS errors and bounds of the observation (``envs.kernels.observe``
    computes the same for N runs at once in the vector environment)."""

    def __init__(self, scenario):
        from ..controllers.guidance import lookahead_distance

        sim = scenario.simulation
        self.dt = sim.dt
        self.n_steps = sim.n_steps
        self.sign = 1.0 if _controller_param(scenario, "guidance.los_sign") == "paper" else -1.0
        self.range_lookahead = _controller_param(scenario, "guidance.range_reference") == "lookahead"
        self.rho_d = float(_controller_param(scenario, "guidance.rho_d"))
        self.symmetric = _controller_param(scenario, "bound.transform") == "symmetric"
        self.scaled = _controller_param(scenario, "bound.bound_init") == "scaled"
        self.ratio = float(_controller_param(scenario, "bound.bound_init_ratio"))
        self.lambda1 = tuple(_controller_param(scenario, "lambda1"))
        self.lambda2 = tuple(_controller_param(scenario, "lambda2"))
        self.lambda3 = tuple(_controller_param(scenario, "lambda3"))
        self.lambda4 = tuple(_controller_param(scenario, "lambda4"))
        self.rho_inf = tuple(_controller_param(scenario, "rho_inf"))
        look = (
            _controller_param(scenario, "guidance.lookahead"),
            _controller_param(scenario, "guidance.lookahead_final"),
            _controller_param(scenario, "guidance.lookahead_tau"),
        )
        self.along_track = bool(_controller_param(scenario, "guidance.along_track"))
        self.along_track_cap = float(_controller_param(scenario, "guidance.along_track_cap"))
        self.along_track_slope = float(_controller_param(scenario, "guidance.along_track_slope"))
        self.capture_lookahead_min = float(_controller_param(scenario, "guidance.capture_lookahead_min"))
        self.slope_knee = float(_controller_param(scenario, "guidance.along_track_slope_knee"))
        self.slope_far = float(_controller_param(scenario, "guidance.along_track_slope_far"))
        inner, outer = _controller_param(scenario, "guidance.along_track_cap_band")
        # the controller's "off" spelling of the cap's ramp (controllers/paper.py, paper_kernel)
        self.cap_band = (float(inner), float(outer)) if math.isfinite(outer) else (0.0, -1.0)
        # per sample k: p_h, p_h', p_h'' (9) and L(t_k), L'(t_k): the scalar blocks, once
        n = self.n_steps + 1
        table = np.empty((n, 11))
        for k in range(n):
            t = k * self.dt
            ref = scenario.reference.sample(t)
            table[k] = tuple(ref.p) + tuple(ref.dp) + tuple(ref.ddp) + tuple(lookahead_distance(t, *look))
        self.table = table
        self._columns = tuple(table[:, j] for j in range(11))

    def reference(self, k: int):
        """p_h at sample k."""
        row = self.table[k]
        return float(row[0]), float(row[1]), float(row[2])

    @property
    def guidance_args(self):
        """What ``envs.kernels.observe`` needs of the guidance, as plain values."""
        return (
            self.sign,
            self.along_track,
            self.along_track_cap,
            self.along_track_slope,
            self.capture_lookahead_min,
            self.cap_band[0],
            self.cap_band[1],
            self.range_lookahead,
            self.rho_d,
            self.slope_knee,
            self.slope_far,
        )

    def errors(self, k: int, eta, nu):
        """(delta, target) at sample k (``envs.kernels.observe`` of one run).

        The scenario controller's guidance (pursuit of p_h + L t, or the
        along-track point), with L = L(t): a speed-scheduled lookahead
        (``lookahead_speed_gain``) reads the paper controller's own filtered
        surge command, which another agent does not have, and is left out."""
        from .kernels import guidance_errors

        delta, target = guidance_errors(
            self.table[k], tuple(float(x) for x in eta), tuple(float(x) for x in nu), *self.guidance_args
        )
        return tuple(delta), tuple(target)

    @property
    def floor(self):
        """lambda4 rho_inf per channel: the bound's limit."""
        return tuple(self.lambda4[i] * self.rho_inf[i] for i in range(3))

    def initial_lambda3(self, delta0):
        """lambda3 per channel from delta(0) (floats), as the paper controller's ``bound_init``."""
        from ..controllers.performance import lambda3_for_initial_bound

        if not self.scaled:
            return self.lambda3
        out = []
        for i in range(3):
            s0 = 1.0 if self.symmetric else (1.0 if delta0[i] >= 0 else -1.0)
            out.append(
                lambda3_for_initial_bound(
                    abs(delta0[i]), self.ratio, self.lambda1[i], self.lambda4[i], self.rho_inf[i], s0
                )
            )
        return tuple(out)

    def initial_sign(self, delta0):
        return (1.0, 1.0, 1.0) if self.symmetric else tuple(1.0 if d >= 0 else -1.0 for d in delta0)

    def bound(self, t, s0, lambda3):
        """varpi of (23) without the widening W, per channel."""
        from ..controllers.performance import transient

        floor = self.floor
        return tuple(transient(t, s0[i], self.lambda1[i], self.lambda2[i], lambda3[i])[0] + floor[i] for i in range(3))
