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
  feed-forward terms dominate once v_e is small), so the paper's reading
  tracks worse than the command it replaces (docs/triggers.md measures it).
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

from dataclasses import dataclass

from auv_mujoco.params import param

from .base import Trigger


def check_jbar(prefix, j, j_bar, mu, mu_name):
    """The condition of (48)-(50): jbar > j / (1 - mu) in every channel."""
    from auv_mujoco.errors import ScenarioError

    for i, ch in enumerate("uqr"):
        need = j[i] / (1.0 - mu[i])
        if not j_bar[i] > need:
            raise ScenarioError(f"{prefix}.j_bar[{i}]", j_bar[i],
                                f"j_bar > j / (1 - {mu_name}) = {need:.4g} in channel {ch}")


@dataclass(frozen=True)
class DynamicRelativeThresholdParams:
    mu0: tuple = param([0.02, 0.02, 0.02], kind="floats", length=3, gt=0, lt=1,
                       doc="mu(0) per channel [u, q, r]; Table 3 (r shares q's values, NOTES 11)")
    d_mu: tuple = param([1.0, 1.0, 1.0], kind="floats", length=3, ge=0,
                        doc="decay rate of mu, (51); not in Table 3 (NOTES 11): 1 halves mu0 = 0.02 "
                            "in 50 s, so the threshold tightens slowly over the 40 s run")
    j: tuple = param([2.5, 10.5, 10.5], kind="floats", length=3, gt=0,
                     doc="absolute threshold j (N, N m); Table 3 (NOTES 11)")
    j_bar: tuple = param([12.5, 20.5, 20.5], kind="floats", length=3, gt=0,
                         doc="jbar > j / (1 - mu0); Table 3 (NOTES 11)")
    epsilon: tuple = param([3.0, 3.0, 3.0], kind="floats", length=3, gt=0,
                           doc="smoothing width eps of (48); Table 3")
    transmit: str = param("paper", kind="str", choices=("paper", "command"),
                          doc="what is transmitted: n_v of (48) as printed ('paper'), or the H-infinity "
                              "command tau_av itself with the same threshold (50) and mu (51) ('command'; "
                              "docs/triggers.md: (48) takes its sign from v_e, not from the command)")

    def check(self, prefix):
        check_jbar(prefix, self.j, self.j_bar, self.mu0, "mu0")


class DynamicRelativeThresholdTrigger(Trigger):
    Params = DynamicRelativeThresholdParams

    def __init__(self, params, scenario, xp):
        self.p = params
        self.xp = xp
        # (eps^2, jbar, j) per channel, looked up once
        self._channels = tuple((params.epsilon[i] * params.epsilon[i], params.j_bar[i], params.j[i]) for i in range(3))
        # the relative-threshold baseline shares this update and has no option
        self._send_command = getattr(params, "transmit", "paper") == "command"
        self.reset()

    def reset(self):
        self.held = [0.0, 0.0, 0.0]

    def mu(self, t):
        """mu(t) = mu0 / (1 + d_mu mu0 t), the solution of (51)."""
        p = self.p
        return tuple(p.mu0[i] / (1.0 + p.d_mu[i] * p.mu0[i] * t) for i in range(3))

    def update(self, k, t, output):
        xp = self.xp
        held = self.held
        fired = [None, None, None]
        mus = self.mu(t)
        command, velocity_error = output.command, output.velocity_error
        for i, (eps2, jb, j) in enumerate(self._channels):
            tau = command[i]
            ve = velocity_error[i]
            mu = mus[i]
            if self._send_command:
                n = tau
            else:
                a = ve * tau
                b = ve * jb
                n = -(1.0 + mu) * (a * tau / xp.sqrt(a * a + eps2) + b * jb / xp.sqrt(b * b + eps2))
            if k == 0:
                fire = xp.abs(n) >= 0.0  # every channel transmits at t = 0
            else:
                fire = xp.abs(n - held[i]) >= mu * xp.abs(n) + j
            held[i] = xp.where(fire, n, held[i])
            fired[i] = fire
        return tuple(held), tuple(fired), mus


@dataclass(frozen=True)
class PeriodicParams:
    every: int = param(1, kind="int", ge=1, doc="transmit every this many samples (1: every sample)")


class PeriodicTrigger(Trigger):
    Params = PeriodicParams

    def __init__(self, params, scenario, xp):
        self.every = params.every
        self.xp = xp
        self.reset()

    def reset(self):
        self.held = (0.0, 0.0, 0.0)

    def update(self, k, t, output):
        fire = k % self.every == 0
        if fire:
            self.held = tuple(output.command)
        zero = 0.0 * t
        flags = tuple(self.xp.abs(c) >= 0.0 if fire else self.xp.abs(c) < 0.0 for c in output.command)
        return self.held, flags, (zero, zero, zero)


def _smooth_sign(xp, x, eps):
    """x / sqrt(x^2 + eps^2): the paper's Lemma 3 stand-in for tanh(x / eps)."""
    return x / xp.sqrt(x * x + eps * eps)


_J = [2.5, 10.5, 10.5]
_JBAR = [12.5, 20.5, 20.5]
_EPS = [3.0, 3.0, 3.0]


def _check_mbar(prefix, m, m_bar):
    from auv_mujoco.errors import ScenarioError

    for i, ch in enumerate("uqr"):
        if m_bar[i] != 0.0 and not m_bar[i] > m[i]:
            raise ScenarioError(f"{prefix}.m_bar[{i}]", m_bar[i],
                                f"0 (send tau itself) or m_bar > m = {m[i]:g} in channel {ch} (Xing et al. 2017)")


@dataclass(frozen=True)
class FixedThresholdParams:
    m: tuple = param(_J, kind="floats", length=3, gt=0,
                     doc="threshold m (N, N m) per channel; default: Table 3's j, the absolute part of the "
                         "paper's threshold, so that the two triggers differ only in the relative part")
    m_bar: tuple = param(_JBAR, kind="floats", length=3, ge=0,
                         doc="robustifying amplitude mbar > m (0: send tau); default: Table 3's jbar")
    epsilon: tuple = param(_EPS, kind="floats", length=3, gt=0, doc="smoothing width eps; default: Table 3's")

    def check(self, prefix):
        _check_mbar(prefix, self.m, self.m_bar)


class FixedThresholdTrigger(Trigger):
    """Xing et al. (2017) fixed threshold: transmit w when |w - tau_bar| >= m."""

    Params = FixedThresholdParams

    def __init__(self, params, scenario, xp):
        self.p = params
        self.xp = xp
        self.reset()

    def reset(self):
        self.held = [0.0, 0.0, 0.0]

    def command(self, i, output):
        """w of channel i: tau plus the robustifying term."""
        p = self.p
        tau = output.command[i]
        if p.m_bar[i] == 0.0:
            return tau
        return tau - p.m_bar[i] * _smooth_sign(self.xp, output.velocity_error[i] * p.m_bar[i], p.epsilon[i])

    def update(self, k, t, output):
        xp, held = self.xp, self.held
        fired = [None, None, None]
        for i in range(3):
            w = self.command(i, output)
            fire = xp.abs(w) >= 0.0 if k == 0 else xp.abs(w - held[i]) >= self.p.m[i]
            held[i] = xp.where(fire, w, held[i])
            fired[i] = fire
        zero = 0.0 * t
        return tuple(held), tuple(fired), tuple(zero + m for m in self.p.m)


@dataclass(frozen=True)
class RelativeThresholdParams:
    mu: tuple = param([0.02, 0.02, 0.02], kind="floats", length=3, gt=0, lt=1,
                      doc="constant relative threshold mu; default: Table 3's mu0")
    j: tuple = param(_J, kind="floats", length=3, gt=0, doc="absolute threshold j; default: Table 3's")
    j_bar: tuple = param(_JBAR, kind="floats", length=3, gt=0, doc="jbar > j / (1 - mu); default: Table 3's")
    epsilon: tuple = param(_EPS, kind="floats", length=3, gt=0, doc="smoothing width eps; default: Table 3's")

    def check(self, prefix):
        check_jbar(prefix, self.j, self.j_bar, self.mu, "mu")


class RelativeThresholdTrigger(DynamicRelativeThresholdTrigger):
    """Xing et al. (2017) relative threshold: the paper's trigger with mu constant."""

    Params = RelativeThresholdParams

    def mu(self, t):
        zero = 0.0 * t
        return tuple(zero + mu for mu in self.p.mu)


@dataclass(frozen=True)
class DynamicThresholdParams(FixedThresholdParams):
    lam: float = param(1.0, gt=0, doc="decay rate lambda (1/s) of eta; with theta = 1 s the threshold "
                                      "can grow to 2 m while the error stays small")
    theta: float = param(1.0, gt=0, doc="weight theta (s) of the static condition")
    eta0: float = param(0.0, ge=0, doc="eta(0) (N s): 0 starts as the fixed threshold")


class DynamicThresholdTrigger(FixedThresholdTrigger):
    """Girard (2015) dynamic threshold on the fixed-threshold command w."""

    Params = DynamicThresholdParams

    def __init__(self, params, scenario, xp):
        self.dt = scenario.simulation.dt
        super().__init__(params, scenario, xp)

    def reset(self):
        super().reset()
        self.eta = [self.p.eta0] * 3

    def update(self, k, t, output):
        xp, p, held, eta = self.xp, self.p, self.held, self.eta
        fired = [None, None, None]
        logged = [None, None, None]
        for i in range(3):
            w = self.command(i, output)
            if k == 0:
                fire = xp.abs(w) >= 0.0
            else:
                fire = eta[i] + p.theta * (p.m[i] - xp.abs(w - held[i])) <= 0.0
            held[i] = xp.where(fire, w, held[i])
            fired[i] = fire
            logged[i] = eta[i] + 0.0 * t
            slack = p.m[i] - xp.abs(w - held[i])  # after the decision: e = 0 if it fired
            eta[i] = xp.maximum(eta[i] + self.dt * (slack - p.lam * eta[i]), 0.0 * slack)
        return tuple(held), tuple(fired), tuple(logged)
