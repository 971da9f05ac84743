"""The predefined-time term k(x) of Eqs (36), (39) and (47) (Lemma 2), and the
baselines' terms that take its place (``fixed_time.py``, ``predefined_pi.py``).

    k(x) = c * sig(x)^(2 theta varphi - 2 theta + 1) * (|x|^(2 theta) / 2^theta + zeta)^(2 - varphi),
    c    = 2^(theta - theta varphi - 1) / (theta zeta (1 - varphi) T_c)

with sig(x)^a = |x|^a sign(x) (Remark 5).  For V = x^2/2, x' = -k(x) gives
V' = -V^(theta varphi - theta + 1) (V^theta + zeta)^(2 - varphi) / (theta zeta (1 - varphi) T_c),
whose settling time is at most T_c from any x(0) (NOTES, Lemma 2: the
integral of s^-varphi (s + zeta)^(varphi - 2) over (0, inf) is
1 / (zeta (1 - varphi))).  The denominator printed in (36) and Theorem 1,
zeta^(theta(1-varphi)) T_c, is a misprint of theta zeta (1 - varphi) T_c
(NOTES 3); conditions theta > 0, zeta > 0, 0 < varphi < 1 (NOTES 6).

The compiled closed loop selects the term by ``KTerm.form``; each term's
constants are computed once, in Python, by its class (``kterm()``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from auv_mujoco.core.jit import compiled

PREDEFINED, FIXED, PI, EXPONENTIAL = 0, 1, 2, 3


class KTerm(NamedTuple):
    """Which term and its constants (unused fields are 0)."""

    form: int
    gain: float = 0.0  # c of k(x); k1 of F(x); pi / (p T_c) of the pi-form
    a: float = 0.0  # first exponent
    b: float = 0.0  # second exponent
    c: float = 0.0  # 2^-theta of k(x)
    zeta: float = 0.0
    outer: float = 0.0  # 2 - varphi of k(x)
    k2: float = 0.0  # k2 of F(x)
    p: float = 0.0  # p of the pi- and exponential forms
    Tc: float = 0.0


@compiled
def predefined_time_term(x, gain, inner, two_theta, inv_2_theta, zeta, outer):
    """k(x) of Lemma 2 from its precomputed constants.

    |x|^inner and |x|^(2 theta) are taken through one logarithm,
    exp(a log|x|): k(x) is evaluated nine times a sample ((36), (39), (47)
    in three channels), and one log and two exp cost about half of two
    libm pow calls (the results agree to ~1e-15 relative).
    """
    ax = abs(x)
    if ax == 0.0:
        return math.copysign(gain * 0.0**inner * zeta**outer, x)
    log_ax = math.log(ax)
    return math.copysign(
        gain * math.exp(inner * log_ax) * (math.exp(two_theta * log_ax) * inv_2_theta + zeta) ** outer, x
    )


@compiled
def fixed_time_term(x, k1, k2, a, b):
    """F(x) = k1 sig(x)^a + k2 sig(x)^b (``fixed_time.py``)."""
    ax = abs(x)
    return math.copysign(k1 * ax**a + k2 * ax**b, x)


@compiled
def pi_term(x, gain, p):
    """pi / (p T_c) (sig(x)^(1-p/2) + sig(x)^(1+p/2)) (``predefined_pi.py``)."""
    ax = abs(x)
    h = 0.5 * p
    return math.copysign(gain * (ax ** (1.0 - h) + ax ** (1.0 + h)), x)


@compiled
def exponential_term(x, p, Tc):
    """1 / (p T_c) exp(|x|^p) sig(x)^(1-p) (``predefined_pi.py``)."""
    ax = abs(x)
    return math.copysign(math.exp(ax**p) * ax ** (1.0 - p) / (p * Tc), x)


@compiled
def k_term(kt, x):
    """The term the controller uses in (36), (39) and (47)."""
    if kt.form == PREDEFINED:
        return predefined_time_term(x, kt.gain, kt.a, kt.b, kt.c, kt.zeta, kt.outer)
    if kt.form == FIXED:
        return fixed_time_term(x, kt.gain, kt.k2, kt.a, kt.b)
    if kt.form == PI:
        return pi_term(x, kt.gain, kt.p)
    return exponential_term(x, kt.p, kt.Tc)


@dataclass(frozen=True)
class PredefinedTimeTerm:
    theta: float
    varphi: float
    zeta: float
    Tc: float

    @property
    def gain(self) -> float:
        th, vp = self.theta, self.varphi
        return 2.0 ** (th - th * vp - 1.0) / (th * self.zeta * (1.0 - vp) * self.Tc)

    @property
    def inner_exponent(self) -> float:
        return 2.0 * self.theta * self.varphi - 2.0 * self.theta + 1.0

    def kterm(self) -> KTerm:
        return KTerm(
            PREDEFINED,
            gain=self.gain,
            a=self.inner_exponent,
            b=2.0 * self.theta,
            c=2.0**-self.theta,
            zeta=self.zeta,
            outer=2.0 - self.varphi,
        )

    def __call__(self, x):
        return k_term(self.kterm(), x)

    def settling_time_bound(self) -> float:
        """T_c: the bound Lemma 2 gives for x' = -k(x) from any x(0)."""
        return self.Tc
