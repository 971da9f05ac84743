"""Model uncertainty Delta of Eq. (8) (NOTES 12).

The plant integrates m_j(1 + Dm_j), d_j(1 + Dd_j) and G(1 + Dg); the
controller keeps the nominal Table 2 values.  Eleven numbers per sample,
in the order (Dm_1, Dm_2, Dm_3, Dm_5, Dm_6, Dd_1, Dd_2, Dd_3, Dd_5, Dd_6, Dg):

* ``none``: all zero;
* ``constant``: all equal to ``delta`` (Table 2: 0.1);
* ``random``: each drawn uniformly in [0, delta] anew at every sampling
  instant (Section V's second study: delta = 1).

Random draws come from ``numpy.random.default_rng(seed)`` in blocks; a block
of K draws of 11 equals K successive draws of 11, so a run's sequence does
not depend on the block size (this is what lets a batch member equal the
single run).
"""

from __future__ import annotations

import numpy as np

N_DELTA = 11
_BLOCK = 4096


class UncertaintyStream:
    """Delta for sample k, for one run (``seed`` an int) or a batch (a list)."""

    def __init__(self, mode: str, delta: float, seed, xp_name: str = "scalar"):
        self.mode = mode
        self.delta = float(delta)
        self.batch = xp_name == "array"
        seeds = list(seed) if self.batch else [seed]
        self._rngs = [np.random.default_rng(s) for s in seeds]
        # a batch's block holds K x 11 x runs values: keep it to ~20 MB
        self._size = _BLOCK if not self.batch else max(64, min(_BLOCK, 2 ** 18 // max(1, len(seeds))))
        self._block_start = None
        self._block = None
        if mode == "constant":
            value = self.delta if not self.batch else np.full(len(seeds), self.delta)
            self._constant = tuple(value for _ in range(N_DELTA))
        elif mode == "none":
            value = 0.0 if not self.batch else np.zeros(len(seeds))
            self._constant = tuple(value for _ in range(N_DELTA))
        else:
            self._constant = None

    def draw(self, k: int):
        """The 11 Delta values in force over sample k (its ZOH interval)."""
        if self._constant is not None:
            return self._constant
        size = self._size
        if self._block_start is None or not (self._block_start <= k < self._block_start + size):
            if self._block_start is not None and k != self._block_start + size:
                raise ValueError("random uncertainty is drawn in sample order")
            # (runs, K, 11) -> (K, 11, runs)
            self._block = np.stack([r.random((size, N_DELTA)) * self.delta for r in self._rngs], axis=-1)
            self._block_start = 0 if self._block_start is None else self._block_start + size
        row = self._block[k - self._block_start]
        if self.batch:
            return tuple(row[i] for i in range(N_DELTA))
        return tuple(float(x) for x in row[:, 0])
