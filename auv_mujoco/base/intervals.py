"""Confidence intervals for the shares and medians that Monte-Carlo studies report.

A share measured on N random starts (98.4 % of 1000 within 0.1 m of p_h) is
an estimate of the probability over the envelope's distribution, and two
settings that differ by a few runs in 1000 are not distinguishable.  The
acceptance tier reports, next to each such criterion, the interval that a
reader needs to tell "missed by noise" from "missed":

* :func:`wilson_interval`: the Wilson score interval for a binomial
  proportion (E. B. Wilson, J. Amer. Statist. Assoc. 22, 1927), the set of p
  that a two-sided score test at level 1 - ``level`` does not reject,
  |k/n - p| <= z sqrt(p (1 - p) / n).  Unlike the normal ("Wald") interval it
  stays inside [0, 1] and keeps its coverage near 0 and 1, where the
  acceptance targets (99 %, 0 runs) sit.  scipy.stats computes it
  (``binomtest(k, n).proportion_ci(method="wilson")``; scipy is a runtime
  dependency for ``auv-track reach``'s search).
* :func:`median_interval`: the distribution-free interval
  [X_(j), X_(k)] of order statistics for the median: the number of samples
  below the median is Binomial(n, 1/2), so P(X_(j) <= m <= X_(k)) =
  P(j <= B <= k - 1) for any continuous distribution, and the ranks are the
  narrowest symmetric pair with at least ``level``.  Unsettled runs (inf)
  are valid samples: they only move the upper end.

The median's interval stays written here: scipy has no order-statistic
interval for a quantile that keeps unsettled runs (inf) as samples.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

DEFAULT_LEVEL = 0.95  # the level every study reports its intervals at


def _z(level: float) -> float:
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level!r}")
    return NormalDist().inv_cdf(0.5 + level / 2.0)


def wilson_interval(successes: int, n: int, level: float = DEFAULT_LEVEL) -> tuple[float, float]:
    """(low, high) of the Wilson score interval for ``successes`` of ``n``; (0, 1) for n = 0."""
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= n:
        raise ValueError(f"successes must lie in [0, n = {n}], got {successes!r}")
    _z(level)  # validates the level: scipy takes 0 and 1 too
    from scipy.stats import binomtest  # on use: a Monte-Carlo worker does not import scipy

    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=level, method="wilson")
    # at k = 0 or n one end is exactly 0 or 1 (scipy's closed form gives it up to rounding)
    low = 0.0 if successes == 0 else max(0.0, float(ci.low))
    high = 1.0 if successes == n else min(1.0, float(ci.high))
    return low, high


def median_ranks(n: int, level: float = DEFAULT_LEVEL) -> tuple[int, int] | None:
    """The 1-based ranks (j, k), j + k = n + 1, of the narrowest symmetric order-statistic interval for the
    median with coverage P(j <= B <= n - j), B ~ Binomial(n, 1/2), at least ``level``; None if even
    [X_(1), X_(n)] (coverage 1 - 2^(1 - n)) falls short."""
    _z(level)  # validates the level
    if n <= 0:
        return None
    # P(B <= j - 1) term by term, the terms from log-gamma (2^-n underflows harmlessly to 0 for large n;
    # exact integer counts would cost O(n^2) bits for the 10^5 runs a large study may have)
    log_total = n * math.log(2.0)
    lgamma_n = math.lgamma(n + 1)
    best = None
    below = 0.0  # P(B <= j - 1)
    for j in range(1, (n + 1) // 2 + 1):
        below += math.exp(lgamma_n - math.lgamma(j) - math.lgamma(n - j + 2) - log_total)  # P(B = j - 1)
        # P(j <= B <= n - j) = 1 - 2 P(B <= j - 1), by the symmetry of Binomial(n, 1/2)
        if 1.0 - 2.0 * below >= level:
            best = (j, n + 1 - j)
        else:
            break
    return best


def median_interval(values, level: float = DEFAULT_LEVEL) -> tuple[float, float]:
    """(low, high) bounds on the median of the distribution ``values`` are drawn from (inf allowed);
    (-inf, inf) if there are too few values for ``level``."""
    x = np.sort(np.asarray(values, float))
    ranks = median_ranks(len(x), level)
    if ranks is None:
        return -math.inf, math.inf
    j, k = ranks
    return float(x[j - 1]), float(x[k - 1])
