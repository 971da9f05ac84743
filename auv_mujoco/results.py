"""One results object per run: time series, failure, summary; saved as .npz.

A run's log is one preallocated float array (samples x columns); named
series are views into it (``results["bound"]`` is samples x 3).  Plots and
tables read a :class:`Results` and never re-simulate.

Saved layout of ``save(directory)``:

* ``results.npz``: ``time`` and one array per series (below), plus
  ``trigger_instants_u/q/r`` (s);
* ``scenario.toml``: the resolved scenario (every default filled in);
* ``summary.json``: :meth:`Results.summary`.

Series (width): time (1), eta (5) = x, y, z, theta, psi; nu (5) = u, v, w,
q, r; reference (3) = p_h; target (3) = LOS target point; the controller's
diagnostics (``los`` (rho_e, theta_e, phi_e), ``delta`` (the controlled
errors rho_e - rho_d, theta_e, phi_e), ``bound`` varpi, ``xi``, ``alpha``,
``alpha_c``, ``velocity_error`` v_e, ...); command tau_a (3); held tau_bar
(3); applied tau_s (3); triggered (3, 0/1); mu (3); saturated (3, 0/1);
uncertainty (11, the Delta in force over each sample).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

BASE_BEFORE = (("time", 1), ("eta", 5), ("nu", 5), ("reference", 3), ("target", 3))
BASE_AFTER = (("command", 3), ("held", 3), ("applied", 3), ("triggered", 3), ("mu", 3), ("saturated", 3),
              ("uncertainty", 11))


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


def _clean(x):
    """A JSON-safe float (NaN and inf become None)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _per_channel(values, keys=("rho", "theta", "phi")):
    return {k: _clean(v) for k, v in zip(keys, values)}


@dataclass
class Results:
    log: np.ndarray
    layout: Layout
    scenario: dict
    failure: dict | None = None
    wall_time_s: float = 0.0
    plant: str = ""
    extra: dict = field(default_factory=dict)

    def __getitem__(self, name) -> np.ndarray:
        return self.log[:, self.layout.slice(name)]

    @property
    def time(self) -> np.ndarray:
        return self.log[:, 0]

    @property
    def completed(self) -> bool:
        return self.failure is None

    @property
    def samples(self) -> int:
        return self.log.shape[0]

    @property
    def Tc(self) -> float:
        return float(self.scenario.get("controller", {}).get("Tc", 5.0))

    def trigger_instants(self, channel: int) -> np.ndarray:
        return self.time[self["triggered"][:, channel] > 0.5]

    # ------------------------------------------------------------------ summary
    def summary(self) -> dict:
        """Every summary metric of the run, JSON-safe (no NaN)."""
        from .metrics import summarize

        return summarize(self)

    # ------------------------------------------------------------------ files
    def save(self, directory) -> Path:
        from .scenario import dump_toml

        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        arrays = {name: self[name] for name in self.layout.names}
        for i, ch in enumerate("uqr"):
            arrays[f"trigger_instants_{ch}"] = self.trigger_instants(i)
        meta = {"layout": [list(c) for c in self.layout.columns], "failure": self.failure,
                "wall_time_s": self.wall_time_s, "plant": self.plant, "extra": self.extra}
        # One copy of the data: the series; load() reassembles the log from the layout.
        np.savez_compressed(out / "results.npz", _meta=np.array(json.dumps(meta)), **arrays)
        (out / "scenario.toml").write_text(dump_toml(self.scenario))
        (out / "summary.json").write_text(json.dumps(self.summary(), indent=2) + "\n")
        return out

    @classmethod
    def load(cls, directory) -> "Results":
        import tomllib

        d = Path(directory)
        with np.load(d / "results.npz", allow_pickle=False) as data:
            meta = json.loads(str(data["_meta"]))
            layout = Layout(tuple(tuple(c) for c in meta["layout"]))
            log = np.column_stack([data[name].reshape(data[name].shape[0], -1) for name in layout.names])
        scenario = tomllib.loads((d / "scenario.toml").read_text())
        return cls(log=log, layout=layout, scenario=scenario, failure=meta["failure"],
                   wall_time_s=meta["wall_time_s"], plant=meta["plant"], extra=meta.get("extra", {}))


__all__ = ["Results", "Layout", "column_layout"]
