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
single run).  The compiled loop reads the blocks (:meth:`UncertaintyStream.rows`).
"""

from __future__ import annotations

import numpy as np

N_DELTA = 11
_BLOCK = 4096


class UncertaintyStream:
    """Delta for the samples of one run (``seed`` an int) or of a batch (a sequence of seeds)."""

    def __init__(self, mode: str, delta: float, seed):
        self.mode = mode
        self.delta = float(delta)
        self.batch = not isinstance(seed, (int, np.integer))
        seeds = [int(s) for s in seed] if self.batch else [int(seed)]
        self.n = len(seeds)
        self._rngs = [np.random.default_rng(s) for s in seeds] if mode == "random" else []
        self._next = 0
        self._block_start = None
        self._block = None
        value = self.delta if mode == "constant" else 0.0
        self._constant = None if mode == "random" else np.full((self.n, 1, N_DELTA), value)
        self._constant_tuple = (value,) * N_DELTA

    @property
    def constant(self) -> bool:
        return self._constant is not None

    def rows(self, k0: int, k1: int) -> np.ndarray:
        """(runs, K, 11) Delta of samples k0 ... k1 - 1, or (runs, 1, 11) when
        constant; random rows must be asked for in sample order."""
        if self._constant is not None:
            return self._constant
        if k0 != self._next:
            raise ValueError("random uncertainty is drawn in sample order")
        self._next = k1
        return np.ascontiguousarray(np.stack([r.random((k1 - k0, N_DELTA)) * self.delta for r in self._rngs]))

    def draw(self, k: int):
        """The 11 Delta values in force over sample k of a single run (its ZOH interval)."""
        if self._constant is not None:
            return self._constant_tuple
        if self._block_start is None or not (self._block_start <= k < self._block_start + _BLOCK):
            start = 0 if self._block_start is None else self._block_start + _BLOCK
            if k != start:
                raise ValueError("random uncertainty is drawn in sample order")
            self._block = self.rows(start, start + _BLOCK)[0]
            self._block_start = start
        return tuple(self._block[k - self._block_start].tolist())
