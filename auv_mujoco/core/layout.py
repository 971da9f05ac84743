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

    def column_names(self) -> tuple[str, ...]:
        """One name per column of the log: ``"time"``, then ``series.component`` (``"eta.x"``,
        ``"delta.u"``, ``"uncertainty.m1"``, ...; :data:`COMPONENTS`); a series of width 3 that is not
        listed there is per channel (u, q, r), any other is numbered (``"name.0"``)."""
        out = []
        for name, _, width in self.columns:
            if width == 1:
                out.append(name)
                continue
            parts = COMPONENTS.get(name) or (CHANNELS if width == 3 else tuple(str(i) for i in range(width)))
            out.extend(f"{name}.{part}" for part in parts)
        return tuple(out)


REMUS_SERIES = (("roll", 2), ("actuator_command", 3), ("actuator_actual", 3))  # phi, p; delta_r, delta_s, n

CHANNELS = ("u", "q", "r")  # the controlled channels: surge force, pitch and yaw torques
# the components of the series that are not per channel (Layout.column_names)
COMPONENTS = {
    "eta": ("x", "y", "z", "theta", "psi"),  # NED position (m) and pitch, yaw (rad)
    "nu": ("u", "v", "w", "q", "r"),  # body velocities (m/s, rad/s)
    "reference": ("x", "y", "z"),  # p_h
    "target": ("x", "y", "z"),  # the LOS target point
    # Delta of Eq. (8), the order of components/uncertainty.py
    "uncertainty": ("m1", "m2", "m3", "m5", "m6", "d1", "d2", "d3", "d5", "d6", "g"),
    "roll": ("phi", "p"),
    "actuator_command": ("delta_r", "delta_s", "n"),  # rudder, stern plane (rad), propeller (rpm)
    "actuator_actual": ("delta_r", "delta_s", "n"),
}


def column_layout(diagnostics, extra=()) -> Layout:
    """The log's columns; ``extra`` (name, width) pairs follow the base series (REMUS_SERIES for REMUS)."""
    cols, start = [], 0
    for name, width in BASE_BEFORE + tuple((d, 3) for d in diagnostics) + BASE_AFTER + tuple(extra):
        cols.append((name, start, width))
        start += width
    return Layout(tuple(cols))
