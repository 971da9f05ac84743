"""The predefined-time term k(x) of Eqs (36), (39) and (47) (Lemma 2).

    k(x) = c * sig(x)^(2 theta varphi - 2 theta + 1) * (|x|^(2 theta) / 2^theta + zeta)^(2 - varphi),
    c    = 2^(theta - theta varphi - 1) / (theta zeta (1 - varphi) T_c)

with sig(x)^a = |x|^a sign(x) (Remark 5).  For V = x^2/2, x' = -k(x) gives
V' = -V^(theta varphi - theta + 1) (V^theta + zeta)^(2 - varphi) / (theta zeta (1 - varphi) T_c),
whose settling time is at most T_c from any x(0) (NOTES, Lemma 2: the
integral of s^-varphi (s + zeta)^(varphi - 2) over (0, inf) is
1 / (zeta (1 - varphi))).  The denominator printed in (36) and Theorem 1,
zeta^(theta(1-varphi)) T_c, is a misprint of theta zeta (1 - varphi) T_c
(NOTES 3); conditions theta > 0, zeta > 0, 0 < varphi < 1 (NOTES 6).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PredefinedTimeTerm:
    theta: float
    varphi: float
    zeta: float
    Tc: float

    def __post_init__(self):
        # Constants of the per-sample call, computed once (k is called 9 times a sample).
        th, vp = self.theta, self.varphi
        object.__setattr__(self, "gain", 2.0 ** (th - th * vp - 1.0) / (th * self.zeta * (1.0 - vp) * self.Tc))
        object.__setattr__(self, "inner_exponent", 2.0 * th * vp - 2.0 * th + 1.0)
        object.__setattr__(self, "_two_theta", 2.0 * th)
        object.__setattr__(self, "_inv_2_theta", 2.0 ** -th)
        object.__setattr__(self, "_outer", 2.0 - vp)

    def __call__(self, xp, x):
        ax = xp.abs(x)
        return xp.copysign(
            self.gain * ax ** self.inner_exponent * (ax ** self._two_theta * self._inv_2_theta + self.zeta) ** self._outer,
            x,
        )

    def as_function(self):
        """k(xp, x) as a closure over its constants: the same values, ~25 % less
        call overhead than the bound method (9 calls a sample)."""

        def k(xp, x, g=self.gain, a=self.inner_exponent, b=self._two_theta, c=self._inv_2_theta, z=self.zeta,
              o=self._outer):
            ax = xp.abs(x)
            return xp.copysign(g * ax ** a * (ax ** b * c + z) ** o, x)

        return k

    def settling_time_bound(self) -> float:
        """T_c: the bound Lemma 2 gives for x' = -k(x) from any x(0)."""
        return self.Tc
