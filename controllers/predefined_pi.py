"""Reference 2: a predefined-time controller of another form, in the paper's structure.

The paper compares against "another form of the predefined-time method"
([32]); its reference list is not in our copy (NOTES 15), so this is a
representative of the published predefined-time families, not a copy of
[32]: the paper's LOS / self-adjusting PPC / DSC / H-infinity structure
(``paper.py``) with the term k(x) of (36), (39), (47) replaced by one of

* ``form = "pi"`` (Jimenez-Rodriguez, Munoz-Vazquez, Sanchez-Torres, Defoort
  and Loukianov, "A Lyapunov-like characterization of predefined-time
  stability", IEEE TAC 65(11), 2020, Theorem 2 / Corollary):

      Phi(x) = pi / (p T_c) (sig(x)^(1 - p/2) + sig(x)^(1 + p/2)),  0 < p <= 1,

  so that V = |x| obeys V' = -(pi / (p T_c)) (V^(1-p/2) + V^(1+p/2)) under
  x' = -Phi(x): the integral of p T_c / (pi (V^(1-p/2) + V^(1+p/2))) over
  (0, inf) is T_c (substitute s = V^p: (T_c / pi) int s^-1/2 / (1 + s) ds),
  so T_c is the least upper bound of the settling time;

* ``form = "exponential"`` (Sanchez-Torres, Gomez-Gutierrez, Lopez and
  Loukianov, "A class of predefined-time stable dynamical systems", IMA J.
  Math. Control Inf. 35, 2018):

      Phi(x) = 1 / (p T_c) exp(|x|^p) sig(x)^(1 - p),  0 < p <= 1,

  whose settling time from x(0) is T_c (1 - exp(-|x(0)|^p)) < T_c (the
  integral of p T_c exp(-x^p) x^(p-1)).  It grows like exp(|x|^p): a large
  transformed error xi makes it overflow, which ends the run cleanly.

Both have the least upper bound T_c, as the paper's k(x) does (Lemma 2), so
with the scenario's T_c (5 s) the three predefined-time guarantees are the
same.  The study uses the pi-form with p = 1/2 (exponents 3/4 and 5/4);
p = 1 would give exponents 1/2 and 3/2, the fixed-time Reference 1's family,
so p = 1/2 keeps the two baselines distinct (``docs/baselines.md``).
theta, varphi and zeta are inherited from :class:`PaperParams`, unused, and
validated as there (so every check the paper's parameters get still applies).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from auv_mujoco.base.params import param

from .paper import PaperController, PaperParams
from .predefined_time import EXPONENTIAL, PI, KTerm, k_term


@dataclass(frozen=True)
class PiPredefinedTimeTerm:
    """pi / (p T_c) (sig(x)^(1-p/2) + sig(x)^(1+p/2)) (compiled: ``predefined_time.pi_term``)."""

    p: float
    Tc: float

    @property
    def gain(self) -> float:
        return math.pi / (self.p * self.Tc)

    def kterm(self) -> KTerm:
        return KTerm(PI, gain=self.gain, p=self.p)

    def __call__(self, x):
        return k_term(self.kterm(), x)

    def settling_time(self, x0: float) -> float:
        """Settling time of x' = -Phi(x) from x0: (2 T_c / pi) atan(|x0|^(p/2))."""
        return 2.0 * self.Tc / math.pi * math.atan(abs(x0) ** (0.5 * self.p))

    def settling_time_bound(self) -> float:
        return self.Tc


@dataclass(frozen=True)
class ExponentialPredefinedTimeTerm:
    """1 / (p T_c) exp(|x|^p) sig(x)^(1-p) (compiled: ``predefined_time.exponential_term``)."""

    p: float
    Tc: float

    def kterm(self) -> KTerm:
        return KTerm(EXPONENTIAL, p=self.p, Tc=self.Tc)

    def __call__(self, x):
        return k_term(self.kterm(), x)

    def settling_time(self, x0: float) -> float:
        """Settling time of x' = -Phi(x) from x0: T_c (1 - exp(-|x0|^p))."""
        return self.Tc * -math.expm1(-(abs(x0) ** self.p))

    def settling_time_bound(self) -> float:
        return self.Tc


@dataclass(frozen=True)
class PredefinedPiParams(PaperParams):
    pd_form: str = param(
        "pi",
        kind="str",
        choices=("pi", "exponential"),
        doc="Jimenez-Rodriguez et al. 2020 (pi-form) or Sanchez-Torres et al. 2018 (exponential)",
    )
    pd_p: float = param(0.5, gt=0, le=1, doc="exponent p of the term (0 < p <= 1)")


TERMS = {"pi": PiPredefinedTimeTerm, "exponential": ExponentialPredefinedTimeTerm}


class PredefinedPiController(PaperController):
    """Reference 2: the paper's controller with another predefined-time term."""

    Params = PredefinedPiParams

    @staticmethod
    def make_k_term(params):
        return TERMS[params.pd_form](params.pd_p, params.Tc)
