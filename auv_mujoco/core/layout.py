"""The columns of a run's log: which series, in which order, how wide.

A leaf (no imports from the package): the compiled loop (``kernel``,
all its plant stages) writes its rows in this layout, the scenario checks a
controller's diagnostics against it, and :class:`~auv_mujoco.engine.results.Results`
reads its series through it (``results`` re-exports :class:`Layout` and
:func:`column_layout`, their public home).
"""

from __future__ import annotations

from dataclasses import dataclass

BASE_BEFORE = (("time", 1), ("eta", 5), ("nu", 5), ("reference", 3), ("target", 3))
BASE_AFTER = (
    ("command", 3),
    ("held", 3),
    ("applied", 3),
    ("triggered", 3),
    ("mu", 3),
    ("saturated", 3),
    ("uncertainty", 11),
)


@dataclass(frozen=True)
class Layout:
    columns: tuple  # (name, start, width)

    @property
    def width(self) -> int:
        name, start, width = self.columns[-1]
        return start + width

    def slice(self, name):
        for n, start, width in self.columns:
            if n == name:
                return slice(start, start + width) if width > 1 else start
        raise KeyError(f"no series {name!r}; have: {', '.join(self.names)}")

    @property
    def names(self):
        return tuple(n for n, _, _ in self.columns)


REMUS_SERIES = (("roll", 2), ("actuator_command", 3), ("actuator_actual", 3))  # phi, p; delta_r, delta_s, n


def column_layout(diagnostics, extra=()) -> Layout:
    """The log's columns; ``extra`` (name, width) pairs follow the base series (REMUS_SERIES for REMUS)."""
    cols, start = [], 0
    for name, width in BASE_BEFORE + tuple((d, 3) for d in diagnostics) + BASE_AFTER + tuple(extra):
        cols.append((name, start, width))
        start += width
    return Layout(tuple(cols))
