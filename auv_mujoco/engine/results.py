"""One results object per run: time series, failure, summary; saved as .npz.

A run's log is one preallocated float array (samples x columns); named
series are views into it (``results["bound"]`` is samples x 3).  Plots and
tables read a :class:`Results` and never re-simulate.

Saved layout of ``save(directory)``:

* ``results.npz``: ``time`` and one array per series (below), plus
  ``trigger_instants_u/q/r`` (s);
* ``scenario.toml``: the resolved scenario (every default filled in);
* ``summary.json``: :meth:`Results.summary`;
* ``manifest.json``: the command that wrote the folder and its files (``auv_mujoco.base.atomic``).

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
from ..base.npz import DamagedArchive, read_npz, write_npz
from ..core.layout import REMUS_SERIES, Layout, column_layout
from .metrics import scenario_tc, summarize

# what a run's folder holds (besides its manifest.json): a folder of exactly these, without a manifest,
# is an earlier version's run and may be replaced
RUN_FILES = ("results.npz", "scenario.toml", "summary.json")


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

    def keys(self) -> tuple[str, ...]:
        """The series' names, in the log's order (``results[name]`` reads one): ``time``, ``eta``, ``nu``,
        ``reference``, ``target``, the controller's diagnostics, ``command`` ... ``uncertainty``."""
        return self.layout.names

    def columns(self) -> tuple[str, ...]:
        """The name of every column of the log (``eta.x``, ``delta.u``, ...; :meth:`Layout.column_names`)."""
        return self.layout.column_names()

    def to_dataframe(self):
        """The log as a pandas DataFrame: a row per sample indexed by ``time`` (s), a column per component
        (:meth:`columns`, without ``time``).  ``attrs`` holds the failure, the plant and T_c.

        pandas is the optional extra ``pandas`` (``pip install 'auv-mujoco[pandas]'``).
        """
        try:
            import pandas as pd
        except ImportError as err:
            raise ImportError(f"Results.to_dataframe needs pandas: pip install 'auv-mujoco[pandas]' ({err})") from None
        frame = pd.DataFrame(self.log[:, 1:], columns=list(self.columns()[1:]), index=pd.Index(self.time, name="time"))
        frame.attrs.update(failure=self.failure, plant=self.plant, Tc=self.Tc)
        return frame

    # ------------------------------------------------------------------ summary
    def summary(self) -> dict:
        """Every summary metric of the run, JSON-safe (no NaN); with a planned capture, what it did
        (``capture.capture_record``: a start without a plan says so there)."""
        summary = summarize(self)
        if "capture" in self.extra:
            summary["capture"] = dict(self.extra["capture"])
        return summary

    # ------------------------------------------------------------------ files
    def save(self, directory, report=None, command: str = "Results.save") -> Path:
        """Write the run's folder as a unit (:func:`auv_mujoco.base.atomic.folder`), with a ``manifest.json``
        naming ``command`` and the files.

        A reader sees the earlier run's folder or this one, never a mix.  An existing folder holding
        anything that no run, figure or video of a run put there is refused
        (:class:`~auv_mujoco.base.errors.OutputFolderError`) before anything is written, and nothing in
        it is deleted; an earlier run's folder is replaced whole (its ``figures/`` and video go with it)
        and ``report`` (if given) is told so.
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
        with folder(out, report, kind="run", command=command, legacy=RUN_FILES) as tmp:
            # One copy of the data: the series; load() reassembles the log from the layout.  Compressed at
            # zlib level 1 (base.npz.COMPRESS_LEVEL: most of level 6's saving for a fraction of its time).
            write_npz(tmp / "results.npz", {"_meta": np.array(json.dumps(meta)), **arrays})
            (tmp / "scenario.toml").write_text(scenario, encoding="utf-8")
            (tmp / "summary.json").write_text(summary, encoding="utf-8")
        return out

    @classmethod
    def load(cls, directory) -> "Results":
        """Read a folder written by :meth:`save` (compressed or, as before, not); a damaged one raises
        :class:`~auv_mujoco.base.errors.ScenarioError` naming the file, the field and what is wrong,
        each ``.npy`` header checked before its data is read (:func:`auv_mujoco.base.npz.read_npz`)."""
        import tomllib

        d = Path(directory)
        npz, toml = d / "results.npz", d / "scenario.toml"
        for f in (npz, toml):
            if not f.is_file():
                raise ScenarioError("RUN_DIR", str(d), f"a folder written by `auv-track run` ({f.name} is missing)")

        def bad(f, what):
            return ScenarioError("RUN_DIR", str(f), f"{what}; re-run `auv-track run` to write it again")

        try:
            data = read_npz(npz, kinds={"_meta": "U"}, default_kinds="fiub")
        except DamagedArchive as err:
            raise bad(npz, f"damaged: {err.reason}" + (f" (field {err.member})" if err.member else "")) from None
        if "_meta" not in data:
            raise bad(npz, "not a results archive (no _meta entry)")
        meta = _checked_meta(data["_meta"], lambda what: bad(npz, what))
        layout = Layout(tuple(tuple(c) for c in meta["layout"]))
        missing = [n for n in layout.names if n not in data]
        if missing:
            raise bad(npz, "series missing: " + ", ".join(missing))
        series = {name: data[name] for name in layout.names}
        n = {a.shape[0] if a.ndim else -1 for a in series.values()}
        widths = {name: width for name, _, width in layout.columns}
        if len(n) != 1 or -1 in n or any(int(np.prod(a.shape[1:], dtype=int)) != widths[k] for k, a in series.items()):
            raise bad(npz, "damaged (its series differ in length or width)")
        rows = n.pop()
        time = series["time"].reshape(rows)
        if not np.all(np.isfinite(time)):
            raise bad(npz, f"field time: {int(np.sum(~np.isfinite(time)))} samples are not finite")
        if rows > 1 and not np.all(np.diff(time) > 0):
            raise bad(npz, "field time: not increasing (a reversed or repeated time axis)")
        # reshape with explicit widths: a run that failed at its first sample has 0 rows
        log = (
            np.column_stack([a.reshape(rows, widths[k]).astype(np.float64) for k, a in series.items()])
            if rows
            else np.zeros((0, layout.width))
        )
        try:
            scenario = tomllib.loads(toml.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError) as err:
            raise bad(toml, f"not readable TOML ({type(err).__name__}: {err})") from None
        check_saved_scenario(scenario, str(toml))
        return cls(
            log=log,
            layout=layout,
            scenario=scenario,
            failure=meta["failure"],
            wall_time_s=meta["wall_time_s"],
            plant=meta["plant"],
            extra=meta["extra"],
        )


def _checked_meta(raw: np.ndarray, bad) -> dict:
    """The archive's ``_meta`` entry, every field of the type :meth:`Results.save` writes, else ``bad(what)``."""
    if raw.shape != ():
        raise bad(f"field _meta: a single JSON text (it has shape {raw.shape})")
    try:
        meta = json.loads(str(raw))
    except ValueError as err:
        raise bad(f"field _meta: not JSON ({err})") from None
    if not isinstance(meta, dict):
        raise bad(f"field _meta: a JSON object (it is a {type(meta).__name__})")
    layout = meta.get("layout")
    if not (
        isinstance(layout, list)
        and layout
        and all(
            isinstance(c, list)
            and len(c) == 3
            and isinstance(c[0], str)
            and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in c[1:])
            for c in layout
        )
    ):
        raise bad("field _meta.layout: a list of [name, start, width] (a string and two integers >= 0)")
    start = 0
    for name, first, width in layout:
        if first != start or width < 1:
            raise bad(
                f"field _meta.layout: column {name!r} starts at {first} with width {width}; expected {start}, >= 1"
            )
        start += width
    if layout[0][0] != "time" or layout[0][2] != 1:
        raise bad("field _meta.layout: its first column is time, of width 1")
    failure = meta.get("failure")
    if failure is not None and not (
        isinstance(failure, dict)
        and isinstance(failure.get("channel"), str)
        and isinstance(failure.get("reason"), str)
        and (failure.get("time") is None or _number(failure.get("time")))
    ):
        raise bad(f"field _meta.failure: null or {{time: number, channel: text, reason: text}} (it is {failure!r:.80})")
    wall = meta.get("wall_time_s", 0.0)
    if not _number(wall):
        raise bad(f"field _meta.wall_time_s: a number (it is {wall!r:.40})")
    plant = meta.get("plant", "")
    if not isinstance(plant, str):
        raise bad(f"field _meta.plant: a text (it is {plant!r:.40})")
    extra = meta.get("extra", {})
    if not isinstance(extra, dict):
        raise bad(f"field _meta.extra: a JSON object (it is {extra!r:.40})")
    return {"layout": layout, "failure": failure, "wall_time_s": float(wall), "plant": plant, "extra": extra}


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and bool(np.isfinite(x))


def check_saved_scenario(raw: dict, source: str) -> None:
    """A saved scenario.toml must still be a valid scenario (readers use its values)."""
    from ..schema.scenario import build_scenario  # on use (numba), as in save()

    try:
        build_scenario(raw, source=source)
    except ScenarioError as err:
        raise ScenarioError("RUN_DIR", source, f"not a valid scenario ({err}); re-run `auv-track run`") from None


__all__ = ["Results", "Layout", "column_layout", "REMUS_SERIES"]
