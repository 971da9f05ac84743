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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..base.atomic import folder
from ..base.errors import ScenarioError
from ..core.layout import REMUS_SERIES, Layout, column_layout
from .metrics import scenario_tc, summarize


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
        return scenario_tc(self.scenario)

    def trigger_instants(self, channel: int) -> np.ndarray:
        return self.time[self["triggered"][:, channel] > 0.5]

    # ------------------------------------------------------------------ summary
    def summary(self) -> dict:
        """Every summary metric of the run, JSON-safe (no NaN); with a planned capture, what it did
        (``capture.capture_record``: a start without a plan says so there)."""
        summary = summarize(self)
        if "capture" in self.extra:
            summary["capture"] = dict(self.extra["capture"])
        return summary

    # ------------------------------------------------------------------ files
    def save(self, directory, report=None) -> Path:
        """Write the run's folder as a unit (:func:`auv_mujoco.base.atomic.folder`).

        A reader sees the earlier run's folder or this one, never a mix; an
        earlier folder is replaced whole (its ``figures/`` and video go with
        it) and ``report`` (if given) is told so.
        """
        from ..schema.scenario import dump_toml  # on use: the scenario loads numba; results and metrics do not

        arrays: dict[str, Any] = {name: self[name] for name in self.layout.names}
        for i, ch in enumerate("uqr"):
            arrays[f"trigger_instants_{ch}"] = self.trigger_instants(i)
        meta = {
            "layout": [list(c) for c in self.layout.columns],
            "failure": self.failure,
            "wall_time_s": self.wall_time_s,
            "plant": self.plant,
            "extra": self.extra,
            "samples": self.samples,
        }
        summary = json.dumps(self.summary(), indent=2) + "\n"  # before anything is written: it may raise
        scenario = dump_toml(self.scenario)
        out = Path(directory)
        with folder(out, report) as tmp:
            # One copy of the data: the series; load() reassembles the log from the layout.  Not
            # compressed: zlib took 1.0 s of a 40 s run's 1.2 s `auv-track run` for a 2x smaller
            # file (13 MB instead of 25 MB; float64 logs compress poorly).
            np.savez(tmp / "results.npz", _meta=np.array(json.dumps(meta)), **arrays)
            (tmp / "scenario.toml").write_text(scenario)
            (tmp / "summary.json").write_text(summary)
        return out

    @classmethod
    def load(cls, directory) -> "Results":
        """Read a folder written by :meth:`save`; a damaged one raises
        :class:`~auv_mujoco.base.errors.ScenarioError` naming the file and what is wrong."""
        import tomllib
        import zipfile
        import zlib

        d = Path(directory)
        npz, toml = d / "results.npz", d / "scenario.toml"
        for f in (npz, toml):
            if not f.is_file():
                raise ScenarioError("RUN_DIR", str(d), f"a folder written by `auv-track run` ({f.name} is missing)")

        def bad(f, what):
            return ScenarioError("RUN_DIR", str(f), f"{what}; re-run `auv-track run` to write it again")

        try:
            with np.load(npz, allow_pickle=False) as data:
                if "_meta" not in data.files:
                    raise bad(npz, "not a results archive (no _meta entry)")
                meta = json.loads(str(data["_meta"]))
                layout = Layout(tuple(tuple(c) for c in meta["layout"]))
                missing = [n for n in layout.names if n not in data.files]
                if missing:
                    raise bad(npz, "series missing: " + ", ".join(missing))
                series = {name: data[name] for name in layout.names}
                failure, wall, plant = meta["failure"], float(meta["wall_time_s"]), str(meta["plant"])
                extra = meta.get("extra", {})
        except ScenarioError:
            raise
        except (OSError, EOFError, ValueError, KeyError, TypeError, zipfile.BadZipFile, zlib.error) as err:
            raise bad(npz, f"unreadable or damaged ({type(err).__name__}: {err})") from None
        n = {a.shape[0] for a in series.values()}
        widths = {name: width for name, _, width in layout.columns}
        if len(n) != 1 or any(int(np.prod(a.shape[1:], dtype=int)) != widths[k] for k, a in series.items()):
            raise bad(npz, "damaged (its series differ in length or width)")
        rows = n.pop()
        # reshape with explicit widths: a run that failed at its first sample has 0 rows
        log = (
            np.column_stack([a.reshape(rows, widths[k]) for k, a in series.items()])
            if rows
            else np.zeros((0, layout.width))
        )
        try:
            scenario = tomllib.loads(toml.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
            raise bad(toml, f"not readable TOML ({err})") from None
        check_saved_scenario(scenario, str(toml))
        return cls(
            log=log, layout=layout, scenario=scenario, failure=failure, wall_time_s=wall, plant=plant, extra=extra
        )


def check_saved_scenario(raw: dict, source: str) -> None:
    """A saved scenario.toml must still be a valid scenario (readers use its values)."""
    from ..schema.scenario import build_scenario  # on use (numba), as in save()

    try:
        build_scenario(raw, source=source)
    except ScenarioError as err:
        raise ScenarioError("RUN_DIR", source, f"not a valid scenario ({err}); re-run `auv-track run`") from None


__all__ = ["Results", "Layout", "column_layout", "REMUS_SERIES"]
