"""Event triggers: when the held command tau_bar is updated.

* :class:`DynamicRelativeThresholdTrigger`, the paper's Eqs (48)-(51)
  (NOTES 13):

      n_v = -(1 + mu) ( v_e tau^2 / sqrt(v_e^2 tau^2 + eps^2)
                        + v_e jbar^2 / sqrt(v_e^2 jbar^2 + eps^2) )
      tau_bar = n_v(t_i) on [t_i, t_{i+1})
      t_{i+1} = inf { t : |n_v(t) - tau_bar| >= mu |n_v(t)| + j }
      mu' = -d_mu mu^2,  i.e.  mu(t) = mu0 / (1 + d_mu mu0 t)

  n_v is Xing et al.'s (IEEE TAC 2017) relative-threshold control with
  x / sqrt(x^2 + eps^2) in place of tanh: away from v_e = 0 it is
  -(1 + mu)(|tau| + jbar) sign(v_e).  The condition is checked at the
  sampling instants, so inter-event times are whole samples (>= dt).

  Option ``transmit = "command"`` (off: ``"paper"``, (48) as printed) sends
  the control law's command itself, n_v = tau_av, with the same relative
  threshold (50) and decaying mu (51).  Away from v_e = 0, (48) is
  -(1 + mu)(|tau| + jbar) sign(v_e): it keeps |tau| but takes its sign from
  v_e, which the H-infinity law (47) does not share (its drift and filter
  feed-forward terms dominate once v_e is small); docs/triggers.md measures
  both readings.
* :class:`PeriodicTrigger`: time-triggered, tau_bar = tau every ``every``
  samples (``every = 1``: the untriggered controller).

Baselines of the comparison study (Table 6, ``docs/baselines.md``); the
reference list of the paper is not in our copy (NOTES 15), so these are
the published forms of the families it names:

* :class:`FixedThresholdTrigger` (Xing, Wen, Liu, Su and Cai, "Event-triggered
  adaptive control for a class of uncertain nonlinear systems", IEEE TAC
  62(4), 2017, fixed-threshold strategy):

      w = tau - mbar s(v_e mbar),   s(x) = x / sqrt(x^2 + eps^2)
      tau_bar = w(t_i),  t_{i+1} = inf { t : |w(t) - tau_bar| >= m },  mbar > m

  (``mbar = 0`` sends tau itself: plain send-on-delta).
* :class:`RelativeThresholdTrigger` (Xing et al. 2017, relative-threshold
  strategy): the paper's (48)-(50) with a constant mu (d_mu = 0 in (51)).
* :class:`DynamicThresholdTrigger` (Girard, "Dynamic triggering mechanisms
  for event-triggered control", IEEE TAC 60(7), 2015): the fixed threshold's
  w and an internal variable eta >= 0,

      eta' = -lambda eta + (m - |e|),   e = w - tau_bar,   eta(0) = eta0
      t_{i+1} = inf { t : eta + theta (m - |e|) <= 0 },  i.e. |e| >= m + eta / theta,

  so the threshold is never below the static one (eta >= 0) and it grows,
  up to m (1 + 1 / (lambda theta)), while the error stays small.
  eta is advanced by forward Euler at the sampling instants and kept >= 0
  (Girard's continuous-time eta never leaves [0, inf)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from auv_mujoco.base.params import param
from auv_mujoco.core.jit import Entry, compiled

from .base import Trigger, TriggerKernelSpec

RELATIVE, PERIODIC, FIXED, DYNAMIC = 0, 1, 2, 3
HELD, ETA = 0, 1  # rows of a trigger's state array (3 channels each)


class TriggerKernel(NamedTuple):
    """Every built-in trigger's parameters for the compiled update (unused ones 0)."""

    kind: int  # RELATIVE (the paper's, and mu constant with d_mu = 0), PERIODIC, FIXED, DYNAMIC
    mu0: tuple = (0.0, 0.0, 0.0)
    d_mu: tuple = (0.0, 0.0, 0.0)
    j: tuple = (0.0, 0.0, 0.0)
    j_bar: tuple = (0.0, 0.0, 0.0)
    epsilon: tuple = (1.0, 1.0, 1.0)
    m: tuple = (0.0, 0.0, 0.0)
    m_bar: tuple = (0.0, 0.0, 0.0)
    every: int = 1
    lam: float = 0.0
    theta: float = 1.0
    eta0: float = 0.0
    dt: float = 0.0
    send_command: bool = False  # RELATIVE: transmit tau itself, not n_v of (48) (the paper trigger's transmit option)


@compiled
def smooth_sign(x, eps):
    """x / sqrt(x^2 + eps^2): the paper's Lemma 3 stand-in for tanh(x / eps)."""
    return x / math.sqrt(x * x + eps * eps)


@compiled
def relative_threshold_control(tau, v_e, mu, j_bar, eps):
    """n_v of (48): -(1 + mu) (v_e tau^2 / sqrt(v_e^2 tau^2 + eps^2) + v_e jbar^2 / sqrt(v_e^2 jbar^2 + eps^2))."""
    a = v_e * tau
    b = v_e * j_bar
    return -(1.0 + mu) * (a * tau / math.sqrt(a * a + eps * eps) + b * j_bar / math.sqrt(b * b + eps * eps))


@compiled
def dynamic_mu(mu0, d_mu, t):
    """mu(t) = mu0 / (1 + d_mu mu0 t), the solution of (51)."""
    return mu0 / (1.0 + d_mu * mu0 * t)


@compiled
def robust_command(tau, v_e, m_bar, eps):
    """w = tau - mbar s(v_e mbar) of the fixed threshold (mbar = 0: tau itself)."""
    if m_bar == 0.0:
        return tau
    return tau - m_bar * smooth_sign(v_e * m_bar, eps)


@compiled
def trigger_update(tp, state, k, t, command, velocity_error):
    """One sample of the trigger ``tp.kind`` for the three channels.

    ``state[HELD]`` is tau_bar per channel, ``state[ETA]`` Girard's eta.
    Returns (held, fired, internal), each a 3-tuple; every channel
    transmits at k = 0.
    """
    held = (0.0, 0.0, 0.0)
    fired = (False, False, False)
    internal = (0.0, 0.0, 0.0)
    for i in range(3):
        tau = command[i]
        v_e = velocity_error[i]
        if tp.kind == PERIODIC:
            fire = k % tp.every == 0
            value = tau
            logged = 0.0
        elif tp.kind == RELATIVE:
            mu = dynamic_mu(tp.mu0[i], tp.d_mu[i], t)
            if tp.send_command:
                value = tau
            else:
                value = relative_threshold_control(tau, v_e, mu, tp.j_bar[i], tp.epsilon[i])
            if k == 0:
                fire = abs(value) >= 0.0
            else:
                fire = abs(value - state[HELD, i]) >= mu * abs(value) + tp.j[i]
            logged = mu
        elif tp.kind == FIXED:
            value = robust_command(tau, v_e, tp.m_bar[i], tp.epsilon[i])
            fire = abs(value) >= 0.0 if k == 0 else abs(value - state[HELD, i]) >= tp.m[i]
            logged = tp.m[i]
        else:  # DYNAMIC (Girard 2015)
            value = robust_command(tau, v_e, tp.m_bar[i], tp.epsilon[i])
            eta = state[ETA, i]
            if k == 0:
                fire = abs(value) >= 0.0
            else:
                fire = eta + tp.theta * (tp.m[i] - abs(value - state[HELD, i])) <= 0.0
            logged = eta
        if fire:
            state[HELD, i] = value
        if tp.kind == DYNAMIC:
            slack = tp.m[i] - abs(value - state[HELD, i])  # after the decision: e = 0 if it fired
            eta = eta + tp.dt * (slack - tp.lam * eta)
            state[ETA, i] = 0.0 if eta < 0.0 else eta  # Girard's eta never leaves [0, inf)
        if tp.kind == PERIODIC:
            fire = fire and abs(tau) >= 0.0  # a non-finite command is not a transmission
        held = set3(held, i, state[HELD, i])
        fired = set3(fired, i, fire)
        internal = set3(internal, i, logged)
    return held, fired, internal


@compiled
def set3(values, i, x):
    """The 3-tuple ``values`` with entry i replaced by x."""
    if i == 0:
        return (x, values[1], values[2])
    if i == 1:
        return (values[0], x, values[2])
    return (values[0], values[1], x)


def new_state(tp: TriggerKernel) -> np.ndarray:
    state = np.zeros((2, 3))
    state[ETA] = tp.eta0
    return state


class CompiledTrigger(Trigger):
    """A built-in trigger: :func:`trigger_update` behind the Trigger interface."""

    def __init__(self, params, scenario):
        self.p = params
        self.kernel = self.kernel_params(params, scenario)
        self._update = Entry(trigger_update)
        self.reset()

    @staticmethod
    def kernel_params(params, scenario) -> TriggerKernel:
        raise NotImplementedError

    def kernel_spec(self) -> TriggerKernelSpec:
        """:func:`trigger_update` with :attr:`kernel` (the compiled loop calls it directly)."""
        return TriggerKernelSpec(trigger_update, self.kernel, new_state(self.kernel))

    def reset(self):
        self.state = new_state(self.kernel)

    @property
    def held(self):
        return tuple(self.state[HELD])

    def update(self, k, t, output):
        return self._update(
            self.kernel, self.state, int(k), float(t), tuple(output.command), tuple(output.velocity_error)
        )


def check_jbar(prefix, j, j_bar, mu, mu_name):
    """The condition of (48)-(50): jbar > j / (1 - mu) in every channel."""
    from auv_mujoco.base.errors import ScenarioError

    for i, ch in enumerate("uqr"):
        need = j[i] / (1.0 - mu[i])
        if not j_bar[i] > need:
            raise ScenarioError(
                f"{prefix}.j_bar[{i}]", j_bar[i], f"j_bar > j / (1 - {mu_name}) = {need:.4g} in channel {ch}"
            )


@dataclass(frozen=True)
class DynamicRelativeThresholdParams:
    mu0: tuple = param(
        [0.02, 0.02, 0.02],
        kind="floats",
        length=3,
        gt=0,
        lt=1,
        doc="mu(0) per channel [u, q, r]; Table 3 (r shares q's values, NOTES 11)",
    )
    d_mu: tuple = param(
        [1.0, 1.0, 1.0],
        kind="floats",
        length=3,
        ge=0,
        doc="decay rate of mu, (51); not in Table 3 (NOTES 11): 1 halves mu0 = 0.02 "
        "in 50 s, so the threshold tightens slowly over the 40 s run",
    )
    j: tuple = param(
        [2.5, 10.5, 10.5], kind="floats", length=3, gt=0, doc="absolute threshold j (N, N m); Table 3 (NOTES 11)"
    )
    j_bar: tuple = param(
        [12.5, 20.5, 20.5], kind="floats", length=3, gt=0, doc="jbar > j / (1 - mu0); Table 3 (NOTES 11)"
    )
    epsilon: tuple = param([3.0, 3.0, 3.0], kind="floats", length=3, gt=0, doc="smoothing width eps of (48); Table 3")
    transmit: str = param(
        "paper",
        kind="str",
        choices=("paper", "command"),
        doc="what is transmitted: n_v of (48) as printed ('paper'), or the H-infinity "
        "command tau_av itself with the same threshold (50) and mu (51) ('command'; "
        "docs/triggers.md: (48) takes its sign from v_e, not from the command)",
    )

    def check(self, prefix):
        check_jbar(prefix, self.j, self.j_bar, self.mu0, "mu0")


@dataclass(frozen=True)
class PeriodicParams:
    every: int = param(1, kind="int", ge=1, doc="transmit every this many samples (1: every sample)")


_J = [2.5, 10.5, 10.5]
_JBAR = [12.5, 20.5, 20.5]
_EPS = [3.0, 3.0, 3.0]


def _check_mbar(prefix, m, m_bar):
    from auv_mujoco.base.errors import ScenarioError

    for i, ch in enumerate("uqr"):
        if m_bar[i] != 0.0 and not m_bar[i] > m[i]:
            raise ScenarioError(
                f"{prefix}.m_bar[{i}]",
                m_bar[i],
                f"0 (send tau itself) or m_bar > m = {m[i]:g} in channel {ch} (Xing et al. 2017)",
            )


@dataclass(frozen=True)
class FixedThresholdParams:
    m: tuple = param(
        _J,
        kind="floats",
        length=3,
        gt=0,
        doc="threshold m (N, N m) per channel; default: Table 3's j, the absolute part of the "
        "paper's threshold, so that the two triggers differ only in the relative part",
    )
    m_bar: tuple = param(
        _JBAR,
        kind="floats",
        length=3,
        ge=0,
        doc="robustifying amplitude mbar > m (0: send tau); default: Table 3's jbar",
    )
    epsilon: tuple = param(_EPS, kind="floats", length=3, gt=0, doc="smoothing width eps; default: Table 3's")

    def check(self, prefix):
        _check_mbar(prefix, self.m, self.m_bar)


@dataclass(frozen=True)
class RelativeThresholdParams:
    mu: tuple = param(
        [0.02, 0.02, 0.02],
        kind="floats",
        length=3,
        gt=0,
        lt=1,
        doc="constant relative threshold mu; default: Table 3's mu0",
    )
    j: tuple = param(_J, kind="floats", length=3, gt=0, doc="absolute threshold j; default: Table 3's")
    j_bar: tuple = param(_JBAR, kind="floats", length=3, gt=0, doc="jbar > j / (1 - mu); default: Table 3's")
    epsilon: tuple = param(_EPS, kind="floats", length=3, gt=0, doc="smoothing width eps; default: Table 3's")

    def check(self, prefix):
        check_jbar(prefix, self.j, self.j_bar, self.mu, "mu")


@dataclass(frozen=True)
class DynamicThresholdParams(FixedThresholdParams):
    lam: float = param(
        1.0,
        gt=0,
        doc="decay rate lambda (1/s) of eta; with theta = 1 s the threshold "
        "can grow to 2 m while the error stays small",
    )
    theta: float = param(1.0, gt=0, doc="weight theta (s) of the static condition")
    eta0: float = param(0.0, ge=0, doc="eta(0) (N s): 0 starts as the fixed threshold")


class DynamicRelativeThresholdTrigger(CompiledTrigger):
    """The paper's trigger (48)-(51)."""

    Params = DynamicRelativeThresholdParams

    @staticmethod
    def kernel_params(params, scenario):
        return TriggerKernel(
            RELATIVE,
            mu0=tuple(params.mu0),
            d_mu=tuple(params.d_mu),
            j=tuple(params.j),
            j_bar=tuple(params.j_bar),
            epsilon=tuple(params.epsilon),
            send_command=params.transmit == "command",
        )

    def mu(self, t):
        """mu(t) = mu0 / (1 + d_mu mu0 t), the solution of (51)."""
        tp = self.kernel
        return tuple(dynamic_mu(tp.mu0[i], tp.d_mu[i], float(t)) for i in range(3))


class PeriodicTrigger(CompiledTrigger):
    """Time-triggered: tau_bar = tau every ``every`` samples."""

    Params = PeriodicParams

    @staticmethod
    def kernel_params(params, scenario):
        return TriggerKernel(PERIODIC, every=int(params.every))


class FixedThresholdTrigger(CompiledTrigger):
    """Xing et al. (2017) fixed threshold: transmit w when |w - tau_bar| >= m."""

    Params = FixedThresholdParams

    @staticmethod
    def kernel_params(params, scenario):
        return TriggerKernel(FIXED, m=tuple(params.m), m_bar=tuple(params.m_bar), epsilon=tuple(params.epsilon))

    def command(self, i, output):
        """w of channel i: tau plus the robustifying term."""
        return robust_command(
            float(output.command[i]), float(output.velocity_error[i]), self.kernel.m_bar[i], self.kernel.epsilon[i]
        )


class RelativeThresholdTrigger(DynamicRelativeThresholdTrigger):
    """Xing et al. (2017) relative threshold: the paper's trigger with mu constant (d_mu = 0 in (51))."""

    Params = RelativeThresholdParams

    @staticmethod
    def kernel_params(params, scenario):
        return TriggerKernel(
            RELATIVE,
            mu0=tuple(params.mu),
            d_mu=(0.0, 0.0, 0.0),
            j=tuple(params.j),
            j_bar=tuple(params.j_bar),
            epsilon=tuple(params.epsilon),
        )


class DynamicThresholdTrigger(FixedThresholdTrigger):
    """Girard (2015) dynamic threshold on the fixed-threshold command w."""

    Params = DynamicThresholdParams

    @staticmethod
    def kernel_params(params, scenario):
        return TriggerKernel(
            DYNAMIC,
            m=tuple(params.m),
            m_bar=tuple(params.m_bar),
            epsilon=tuple(params.epsilon),
            lam=float(params.lam),
            theta=float(params.theta),
            eta0=float(params.eta0),
            dt=float(scenario.simulation.dt),
        )

    @property
    def eta(self):
        return tuple(self.state[ETA])
