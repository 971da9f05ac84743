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
* :class:`PeriodicTrigger`: time-triggered, tau_bar = tau every ``every``
  samples (``every = 1``: the untriggered controller).
"""

from __future__ import annotations

from dataclasses import dataclass

from auv_mujoco.params import param

from .base import Trigger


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

    def check(self, prefix):
        from auv_mujoco.errors import ScenarioError

        for i, ch in enumerate("uqr"):
            need = self.j[i] / (1.0 - self.mu0[i])
            if not self.j_bar[i] > need:
                raise ScenarioError(f"{prefix}.j_bar[{i}]", self.j_bar[i],
                                    f"j_bar > j / (1 - mu0) = {need:.4g} in channel {ch}")


class DynamicRelativeThresholdTrigger(Trigger):
    Params = DynamicRelativeThresholdParams

    def __init__(self, params, scenario, xp):
        self.p = params
        self.xp = xp
        self.reset()

    def reset(self):
        self.held = [0.0, 0.0, 0.0]

    def mu(self, t):
        p = self.p
        return tuple(p.mu0[i] / (1.0 + p.d_mu[i] * p.mu0[i] * t) for i in range(3))

    def update(self, k, t, output):
        xp = self.xp
        p = self.p
        held = self.held
        fired = [None, None, None]
        mus = self.mu(t)
        for i in range(3):
            tau = output.command[i]
            ve = output.velocity_error[i]
            mu = mus[i]
            eps2 = p.epsilon[i] * p.epsilon[i]
            jb = p.j_bar[i]
            a = ve * tau
            b = ve * jb
            n = -(1.0 + mu) * (a * tau / xp.sqrt(a * a + eps2) + b * jb / xp.sqrt(b * b + eps2))
            if k == 0:
                fire = xp.abs(n) >= 0.0  # every channel transmits at t = 0
            else:
                fire = xp.abs(n - held[i]) >= mu * xp.abs(n) + p.j[i]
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
