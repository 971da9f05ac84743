"""Reference 1: a fixed-time H-infinity controller in the paper's structure.

The paper compares against "the fixed-time H-infinity controller of [15]"
(Wang et al.); its reference list is not in our copy (NOTES 15), so this is a
faithful representative of that family, not a copy of [15]: the paper's own
LOS / self-adjusting PPC / DSC / H-infinity structure (``paper.py``) with the
predefined-time term k(x) of (36), (39), (47) replaced, everywhere it occurs,
by the classical fixed-time term

    F(x) = k1 sig(x)^a + k2 sig(x)^b,    0 < a < 1 < b,  k1, k2 > 0,

sig(x)^c = |x|^c sign(x).  So the virtual control (36) becomes
alpha = L^-1 [-Phi + varpi^-2 (delta s varpi' - Gamma^-1 (F(xi) + ell xi))],
the filter (38)-(39) alpha_c' = e_c / kappa + F(e_c), and the H-infinity
law (47) ends in -F(v_e).

Settling time of the scalar loop x' = -F(x) (the nominal xi, e_c and v_e
dynamics once the cross terms are cancelled), from any x(0):

* Polyakov (IEEE TAC 57(8), 2012, Lemma 1; with V = |x|):
      T <= T_P = 1 / (k1 (1 - a)) + 1 / (k2 (b - 1));
* Aldana-Lopez, Gomez-Gutierrez, Jimenez-Rodriguez, Sanchez-Torres and
  Defoort (Int. J. Robust Nonlinear Control 29(12), 2019, Lemma 1 with
  k = 1), the least upper bound (x(0) -> infinity):
      T <= T_A = Gamma(m_a) Gamma(m_b) / (k1 (b - a)) (k1 / k2)^m_a,
      m_a = (1 - a) / (b - a),  m_b = (b - 1) / (b - a)
  (the integral of dx / (k1 x^a + k2 x^b) over (0, inf); T_A < T_P).

Gains (``docs/baselines.md``): a = 1/2, b = 3/2, k2 = k1, and k1 chosen so
that the classical bound T_P equals the scenario's T_c (5 s) -- the bound a
fixed-time designer would use, the "conservative estimate" the paper's
introduction refers to.  Then T_A = pi / k1 = 3.93 s: the worst-case settling
of this term is shorter than the predefined-time term's (whose least upper
bound is T_c itself), so Reference 1 is not handicapped by slow gains.
``gain_rule = "tight"`` instead makes T_A = T_c; ``"explicit"`` uses k1, k2
as given.  theta, varphi and zeta (the predefined-time term's exponents)
are inherited from :class:`PaperParams`, unused, and
validated as there (so every check the paper's parameters get still applies).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from auv_mujoco.base.params import param

from .paper import PaperController, PaperParams
from .predefined_time import FIXED, KTerm, k_term


@dataclass(frozen=True)
class FixedTimeTerm:
    """F(x) = k1 sig(x)^a + k2 sig(x)^b (compiled: ``predefined_time.fixed_time_term``)."""

    k1: float
    k2: float
    a: float
    b: float

    def kterm(self) -> KTerm:
        return KTerm(FIXED, gain=self.k1, k2=self.k2, a=self.a, b=self.b)

    def __call__(self, x):
        return k_term(self.kterm(), x)

    def polyakov_bound(self) -> float:
        """T_P = 1/(k1 (1 - a)) + 1/(k2 (b - 1)) (Polyakov 2012)."""
        return 1.0 / (self.k1 * (1.0 - self.a)) + 1.0 / (self.k2 * (self.b - 1.0))

    def tight_bound(self) -> float:
        """T_A, the least upper bound of the settling time (Aldana-Lopez et al. 2019)."""
        a, b = self.a, self.b
        ma, mb = (1.0 - a) / (b - a), (b - 1.0) / (b - a)
        return math.gamma(ma) * math.gamma(mb) / (self.k1 * (b - a)) * (self.k1 / self.k2) ** ma

    def settling_time_bound(self) -> float:
        return self.tight_bound()

    @classmethod
    def for_bound(cls, Tc: float, a: float, b: float, ratio: float = 1.0, rule: str = "polyakov"):
        """Gains k1, k2 = ratio k1 for which the chosen bound equals Tc.

        Both bounds scale as 1 / k1 at a fixed ratio, so k1 is a closed form.
        """
        if rule == "polyakov":
            k1 = (1.0 / (1.0 - a) + 1.0 / (ratio * (b - 1.0))) / Tc
        elif rule == "tight":
            ma, mb = (1.0 - a) / (b - a), (b - 1.0) / (b - a)
            k1 = math.gamma(ma) * math.gamma(mb) / ((b - a) * Tc) * ratio ** (-ma)
        else:
            raise ValueError(rule)
        return cls(k1, ratio * k1, a, b)


@dataclass(frozen=True)
class FixedTimeParams(PaperParams):
    ft_a: float = param(0.5, gt=0, lt=1, doc="exponent a < 1 of F(x) (dominates near 0)")
    ft_b: float = param(1.5, gt=1, doc="exponent b > 1 of F(x) (dominates far from 0)")
    gain_rule: str = param(
        "polyakov",
        kind="str",
        choices=("polyakov", "tight", "explicit"),
        doc="k1 from T_P = T_c (Polyakov's bound), from T_A = T_c (the tight bound), or ft_k1, ft_k2 as given",
    )
    ft_ratio: float = param(1.0, gt=0, doc="k2 / k1 for the 'polyakov' and 'tight' gain rules")
    ft_k1: float = param(0.8, gt=0, doc="k1 for gain_rule = 'explicit' (0.8: T_P = 5 s with a, b = 1/2, 3/2)")
    ft_k2: float = param(0.8, gt=0, doc="k2 for gain_rule = 'explicit'")


class FixedTimeController(PaperController):
    """Reference 1: the paper's controller with a fixed-time term F(x) in place of k(x)."""

    Params = FixedTimeParams

    @staticmethod
    def make_k_term(params):
        if params.gain_rule == "explicit":
            return FixedTimeTerm(params.ft_k1, params.ft_k2, params.ft_a, params.ft_b)
        return FixedTimeTerm.for_bound(params.Tc, params.ft_a, params.ft_b, params.ft_ratio, params.gain_rule)
