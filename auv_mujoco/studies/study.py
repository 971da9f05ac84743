"""The paper's comparison study (Section V, Tables 4-6, Figs 4-12) as data.

The study is a list of named runs (:data:`RUNS`), each an embedded scenario
plus what that run changes: the controller (Reference 1 / 2, Table 4), the
trigger (Table 6) or a few overrides (the fixed bound of Fig. 10).  Every
other setting comes from the scenario files as they are, so the study
follows ``models/paper.toml`` when it changes.  :func:`run_study` runs them
(two worker processes), saves each run's results folder, and
:func:`build_tables` turns the summaries into the tables -- our numbers
beside the paper's (:data:`PAPER`, only ever in columns labelled "paper").

Fairness (``docs/baselines.md``):

* Reference 1 and 2 keep the scenario's whole ``[controller]`` table (PPC,
  repairs, H-infinity gains, T_c) and its trigger; only the time-scaling
  term k(x) differs.
* The baseline triggers take their thresholds from the scenario's paper
  trigger (:data:`MATCHED_TRIGGER_KEYS`): fixed and dynamic threshold m = j,
  mbar = jbar; relative mu = mu0.  They are not tuned to the paper's savings.

A failed run (singular transform, overflow...) is reported in every table
cell that needs it as its failure (time, channel), its reason in a note.
"""

from __future__ import annotations

import copy
import csv
import io
import json
import math
import re
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..base.atomic import folder, note, write_text
from ..base.tables import escape, markdown_table
from ..controllers.base import CHANNELS
from ..engine.results import Results
from ..engine.simulation import simulate
from ..schema.scenario import apply_overrides, build_scenario, raw_controller_alone, read_toml

ERRORS = ("rho", "theta", "phi")


@dataclass(frozen=True)
class StudyRun:
    """One run of the study: an embedded scenario and what this run changes.

    ``controller_from`` takes the whole ``[controller]`` table from another
    embedded scenario; ``controller`` replaces the controller's registry name
    and keeps the ``[controller]`` table (the baselines subclass the paper's
    parameters); ``trigger`` replaces the ``[trigger]`` table by that
    trigger with thresholds matched to the scenario's (see
    :func:`matched_trigger_table`); ``overrides`` are ``(key, value)`` pairs.
    """

    name: str
    scenario: str
    label: str
    controller: str | None = None
    trigger: str | None = None
    overrides: tuple = ()
    controller_from: str | None = None  # take the [controller] table of this scenario


# The NOTES 8-10 readings of the open choices (not repairs): symmetric bound
# and odd transform, varpi' from the transient term, a decaying release.
READINGS = (
    ("controller.bound.transform", "symmetric"),
    ("controller.bound.bound_rate", "transient"),
    ("controller.bound.release", "decay"),
)

RUNS = (
    StudyRun("proposed", "paper", "Proposed method"),
    StudyRun("reference-1", "paper", "Reference 1 (fixed-time H∞)", controller="fixed-time"),
    StudyRun("reference-2", "paper", "Reference 2 (predefined-time, π-form)", controller="predefined-pi"),
    StudyRun("untriggered", "paper", "Proposed, untriggered (every sample)", trigger="periodic"),
    StudyRun("fixed-threshold", "paper", "Proposed, fixed threshold", trigger="fixed-threshold"),
    StudyRun("relative-threshold", "paper", "Proposed, relative threshold", trigger="relative-threshold"),
    StudyRun("dynamic-threshold", "paper", "Proposed, dynamic threshold", trigger="dynamic-threshold"),
    StudyRun("random", "paper-random", "Proposed, random Δ (self-adjusting bound)"),
    StudyRun(
        "random-fixed-bound",
        "paper-random",
        "Random Δ, fixed bound (κ_c1 = 0)",
        overrides=(("controller.kappa_c1", [0.0, 0.0, 0.0]),),
    ),
    # The same pair with the paper's controller as printed (paper-literal's table),
    # read with the NOTES 8-10 readings but none of the repairs: it saturates as
    # the paper's does, so the bound matters (Figs 9-10).
    StudyRun(
        "random-reading",
        "paper-random",
        "Random Δ, paper's controller (NOTES 8-10 readings)",
        controller_from="paper-literal",
        overrides=READINGS,
    ),
    StudyRun(
        "random-reading-fixed-bound",
        "paper-random",
        "Random Δ, paper's controller (NOTES 8-10 readings), fixed bound (κ_c1 = 0)",
        controller_from="paper-literal",
        overrides=READINGS + (("controller.kappa_c1", [0.0, 0.0, 0.0]),),
    ),
    StudyRun("literal", "paper-literal", "Paper-literal configuration"),
)

# The paper's numbers, as printed (Tables 4-6, Section V text).
PAPER = {
    "table4": {
        "reference-1": (0.491245, 0.345309, 0.123220),
        "reference-2": (0.452740, 0.125720, 0.160444),
        "proposed": (0.236180, 0.124622, 0.093847),
    },
    "table5": {"samples": 40001, "triggers": (1169, 1201, 1527), "saved": (0.9708, 0.9700, 0.9618)},
    "table6": {
        "fixed-threshold": (0.8761, 0.8101, 0.8051),
        "dynamic-threshold": (0.9239, 0.8846, 0.9108),
        "proposed": (0.9708, 0.9700, 0.9618),
    },
    "random": (0.196804, 0.039371, 0.067492),
    "fixed_bound": "singular (Fig. 10, point C) after saturation at about 3 s",
    "random_bound": "no singularity (Fig. 9)",
}

# Which key of the paper trigger's table sets each baseline trigger's key.
MATCHED_TRIGGER_KEYS = {
    "fixed-threshold": {"m": "j", "m_bar": "j_bar", "epsilon": "epsilon"},
    "dynamic-threshold": {"m": "j", "m_bar": "j_bar", "epsilon": "epsilon"},
    "relative-threshold": {"mu": "mu0", "j": "j", "j_bar": "j_bar", "epsilon": "epsilon"},
    "periodic": {},
    "paper": {"mu0": "mu0", "d_mu": "d_mu", "j": "j", "j_bar": "j_bar", "epsilon": "epsilon"},
}

DIAGNOSIS = "docs/diagnosis.md"


def matched_trigger_table(name: str, scenario_trigger: dict) -> dict:
    """The ``[trigger]`` table of trigger ``name`` with the thresholds of the
    scenario's trigger (when that is the paper's); otherwise its defaults."""
    table = {"name": name}
    if scenario_trigger.get("name") == "paper":
        for key, source in MATCHED_TRIGGER_KEYS.get(name, {}).items():
            if source in scenario_trigger:
                table[key] = copy.deepcopy(scenario_trigger[source])
    return table


def run_scenario(run: StudyRun, plant: str | None = None, overrides=()):
    """The validated scenario of one study run."""
    raw, label = read_toml(run.scenario)
    raw = copy.deepcopy(raw)
    if run.controller_from is not None:
        other, other_label = read_toml(run.controller_from)
        raw["controller"] = copy.deepcopy(other["controller"])
        label = f"{label} with the [controller] of {other_label}"
    if run.controller is not None:
        raw.setdefault("controller", {})["name"] = run.controller
    if run.trigger is not None:
        raw["trigger"] = matched_trigger_table(run.trigger, raw.get("trigger", {}))
    apply_overrides(raw, list(run.overrides) + list(overrides))
    if plant:
        apply_overrides(raw, [("plant.name", plant)])
    # the paper's study measures the paper's controller: no plan in front of it (controller_alone)
    return build_scenario(raw_controller_alone(raw), source=label)


KIND = "reproduce"  # the study folder's kind in its manifest.json (base.atomic)
_LEGACY = re.compile(
    r"(tables\.md|study\.json|[\w.-]+\.csv|runs/|runs/[\w.-]+/|runs/[\w.-]+/(results\.npz|scenario\.toml|summary\.json)"
    r"|figures/|figures/fig\d\d[\w.-]*\.(png|pdf|svg))"
)


def legacy_name(name: str) -> bool:
    """What `reproduce` wrote into its folder before folders had a manifest (relative names)."""
    return _LEGACY.fullmatch(name) is not None


_PROGRESS_QUEUE = None  # set in each worker process by _init_worker


def _init_worker(queue):
    global _PROGRESS_QUEUE
    _PROGRESS_QUEUE = queue


def _execute(run: StudyRun, plant, overrides, out_dir) -> dict:
    """One run in a worker: simulate, save, summarise (never raises)."""
    start = time.perf_counter()
    queue = _PROGRESS_QUEUE
    report = None if queue is None else (lambda done, total: queue.put((run.name, done / total)))
    try:
        scenario = run_scenario(run, plant, overrides)
        results = simulate(scenario, progress=report)
        folder = Path(out_dir) / "runs" / run.name
        results.save(folder, command="auv-track reproduce")
        summary = results.summary()
        return {
            "name": run.name,
            "summary": summary,
            "results_dir": str(folder),
            "source": scenario.source,
            "controller": scenario.controller.name,
            "trigger": scenario.trigger.name,
            "plant": scenario.plant.name,
            "wall_time_s": time.perf_counter() - start,
        }
    except Exception as err:  # a bad scenario or a bug must not sink the other runs
        return {
            "name": run.name,
            "summary": None,
            "results_dir": None,
            "source": run.scenario,
            "controller": run.controller,
            "trigger": run.trigger,
            "plant": plant,
            "error": f"{type(err).__name__}: {err}",
            "traceback": traceback.format_exc(),
            "wall_time_s": time.perf_counter() - start,
        }


def run_study(
    out_dir, plant: str | None = None, overrides=(), runs=RUNS, workers: int = 2, progress=None, executor=None
) -> dict:
    """Run every study run (``workers`` processes, or the tasks on ``executor``,
    any ``concurrent.futures.Executor``; the workers write into ``out_dir``,
    which on several machines must be a shared folder), save each under
    ``out_dir/runs/<name>``; return {name: record} in the study's order."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    overrides = tuple(overrides)
    records = {}
    total = len(runs)
    if progress is not None:
        progress(0, total, "")
    if executor is not None:
        # an absolute folder: a worker process need not share our working directory
        futures = [executor.submit(_execute, run, plant, overrides, out_dir.resolve()) for run in runs]
        for i, future in enumerate(as_completed(futures)):
            rec = future.result()
            records[rec["name"]] = rec
            if progress is not None:
                progress(i + 1, total, f"{i + 1}/{total} runs")
    elif workers <= 1:
        for i, run in enumerate(runs):
            records[run.name] = _execute(run, plant, overrides, out_dir)
            if progress is not None:
                progress(i + 1, total, f"{i + 1}/{total} runs")
    else:
        _run_pool(runs, plant, overrides, out_dir, workers, records, progress)
    by_name = {run.name: run for run in runs}
    for name, rec in records.items():
        run = by_name[name]
        rec.update(label=run.label, scenario=run.scenario, spec=asdict(run))
    return {run.name: records[run.name] for run in runs}


def _run_pool(runs, plant, overrides, out_dir, workers, records, progress):
    """The runs in ``workers`` processes; each reports its fraction done
    through a queue, so the bar moves within runs, not only between them."""
    import multiprocessing
    import queue as queue_module

    total = len(runs)
    fraction = {run.name: 0.0 for run in runs}
    manager = multiprocessing.Manager() if progress is not None else None
    q = manager.Queue() if manager is not None else None
    try:
        with ProcessPoolExecutor(max_workers=workers, initializer=_init_worker, initargs=(q,)) as pool:
            pending = {pool.submit(_execute, run, plant, overrides, out_dir) for run in runs}
            while pending:
                done = {f for f in pending if f.done()}
                for fut in done:
                    rec = fut.result()
                    records[rec["name"]] = rec
                    fraction[rec["name"]] = 1.0
                pending -= done
                if q is not None:
                    try:
                        while True:
                            name, frac = q.get_nowait()
                            if fraction[name] < 1.0:
                                fraction[name] = frac
                    except queue_module.Empty:
                        pass
                    # per-mille steps so the bar redraws only when it moves
                    progress(int(1000 * sum(fraction.values())), 1000 * total, f"{len(records)}/{total} runs")
                if pending:
                    time.sleep(0.1)
    finally:
        if manager is not None:
            manager.shutdown()


# ---------------------------------------------------------------------------- tables


@dataclass
class Table:
    """One table: a title, column names, rows of cells (number, str or None)
    and notes (failure reasons, links).  Markdown and CSV render the same rows."""

    key: str
    title: str
    columns: list
    rows: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    formats: dict = field(default_factory=dict)  # column -> format spec for Markdown

    def markdown(self) -> str:
        def cell(col, v):
            if v is None:
                return "–"
            if isinstance(v, bool):
                return "yes" if v else "no"
            if isinstance(v, (int, float)):
                spec = self.formats.get(col, ".6g")
                return format(v, spec)
            return str(v)

        lines = [f"### {self.title}", ""] + markdown_table(
            [escape(c) for c in self.columns],  # a literal | would split the Markdown cell
            ([escape(cell(c, v)) for c, v in zip(self.columns, row)] for row in self.rows),
        )
        if self.notes:
            lines.append("")
            lines.extend(f"- {n}" for n in self.notes)
        return "\n".join(lines) + "\n"

    def csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for row in self.rows:
            w.writerow(["" if v is None else (repr(v) if isinstance(v, float) else v) for v in row])
        return buf.getvalue()

    def as_dict(self) -> dict:
        return {"title": self.title, "columns": self.columns, "rows": self.rows, "notes": self.notes}


def failure_text(rec) -> str | None:
    """'failed at t = 0.003 s (u)' for a failed run, None for a completed one."""
    s = rec.get("summary")
    if s is None:
        return "error (not run)"
    f = s.get("failure")
    if f is None:
        return None
    t = f.get("time")
    return f"failed at t = {t:.3f} s ({f.get('channel')})" if t is not None else f"failed ({f.get('channel')})"


def failure_note(name, rec) -> str | None:
    s = rec.get("summary")
    if s is None:
        return f"`{name}`: not run: {rec.get('error')}"
    f = s.get("failure")
    if f is None:
        return None
    return f"`{name}`: t = {f['time']:.3f} s, channel {f['channel']}: {f['reason']}"


def _status(rec):
    return failure_text(rec) or "completed"


def _value(rec, *path):
    """A summary value, or None if the run failed (its partial numbers stay in the JSON)."""
    s = rec.get("summary")
    if s is None or s.get("failure") is not None:
        return None
    for p in path:
        s = s[p]
    return s


def _notes(records, names):
    return [n for n in (failure_note(name, records[name]) for name in names if name in records) if n]


# The mean errors are those of the controlled errors delta (metrics.py): with
# the repaired default's range_reference = "lookahead", delta_u = rho_e - L(t)
# is the range to the lookahead point, not to p_h; this column is |p - p_h|.
DISTANCE = "mean distance to p_h (m) ours"


def table4(records) -> Table:
    cols = ["Method", "Status"]
    for e, sym in zip(ERRORS, ("ρ_e (m)", "θ_e (rad)", "φ_e (rad)")):
        cols += [f"mean {sym} ours", f"mean {sym} paper"]
    cols += [DISTANCE]
    t = Table(
        "table4",
        "Table 4 — mean LOS errors (proposed trigger for every method)",
        cols,
        formats={c: ".6f" for c in cols[2:]},
    )
    for name in ("reference-1", "reference-2", "proposed"):
        if name not in records:
            continue
        rec = records[name]
        row = [rec["label"], _status(rec)]
        for i, e in enumerate(ERRORS):
            row += [_value(rec, "mean_abs_error", e), PAPER["table4"][name][i]]
        row += [_value(rec, "distance_to_reference", "mean")]
        t.rows.append(row)
    t.notes = _notes(records, ("reference-1", "reference-2", "proposed"))
    return t


def table5(records) -> Table:
    cols = [
        "Channel",
        "Status",
        "samples ours",
        "samples paper",
        "triggers ours",
        "triggers paper",
        "saved ours",
        "saved paper",
    ]
    t = Table("table5", "Table 5 — proposed event trigger", cols, formats={"saved ours": ".2%", "saved paper": ".2%"})
    rec = records.get("proposed")
    if rec is None:
        return t
    p = PAPER["table5"]
    for i, ch in enumerate(CHANNELS):
        t.rows.append(
            [
                f"τ_{ch}",
                _status(rec),
                _value(rec, "samples"),
                p["samples"],
                _value(rec, "triggers", ch),
                p["triggers"][i],
                _value(rec, "saved", ch),
                p["saved"][i],
            ]
        )
    t.notes = _notes(records, ("proposed",))
    return t


TABLE6_RUNS = (
    ("fixed-threshold", "fixed threshold"),
    ("dynamic-threshold", "dynamic threshold"),
    ("proposed", "proposed"),
)
TABLE6_EXTRA = (("relative-threshold", "relative threshold"), ("untriggered", "untriggered"))


def table6(records) -> Table:
    cols = ["Channel"]
    for name, label in TABLE6_RUNS:
        cols += [f"{label} ours", f"{label} paper"]
    for name, label in TABLE6_EXTRA:
        cols += [f"{label} ours"]
    t = Table(
        "table6",
        "Table 6 — saved share of transmissions (1 − triggers / samples), proposed controller",
        cols,
        formats={c: ".2%" for c in cols[1:]},
    )
    for i, ch in enumerate(CHANNELS):
        row = [f"τ_{ch}"]
        for name, _ in TABLE6_RUNS:
            rec = records.get(name)
            row += [
                (_value(rec, "saved", ch) if _value(rec, "saved", ch) is not None else failure_text(rec))
                if rec
                else None,
                PAPER["table6"][name][i],
            ]
        for name, _ in TABLE6_EXTRA:
            rec = records.get(name)
            row += [
                (_value(rec, "saved", ch) if _value(rec, "saved", ch) is not None else failure_text(rec))
                if rec
                else None
            ]
        t.rows.append(row)
    t.notes = _notes(records, [n for n, _ in TABLE6_RUNS + TABLE6_EXTRA])
    return t


def _bound_outcome(rec):
    s = rec.get("summary")
    if s is None:
        return "error (not run)", None, None, None
    f = s.get("failure")
    if f is None:
        return "completed, no singularity", None, None, s["bound_violations"]
    return "failed", f["time"], f["channel"], f["reason"]


def table_random(records) -> Table:
    cols = ["Run", "Status"]
    for e, sym in zip(ERRORS, ("ρ_e (m)", "θ_e (rad)", "φ_e (rad)")):
        cols += [f"mean {sym} ours", f"mean {sym} paper"]
    cols += [DISTANCE]
    cols += [f"saved τ_{ch} ours" for ch in CHANNELS] + [f"saturated τ_{ch} ours" for ch in CHANNELS]
    fmt = {c: ".6f" for c in cols[2:9]}
    fmt.update({c: ".2%" for c in cols[9:]})
    t = Table(
        "random", "Random Δ study (Figs 7-12) — proposed method, Δ ~ U[0, 1] redrawn every sample", cols, formats=fmt
    )
    if "random" in records:
        rec = records["random"]
        row = [rec["label"], _status(rec)]
        for i, e in enumerate(ERRORS):
            row += [_value(rec, "mean_abs_error", e), PAPER["random"][i]]
        row += [_value(rec, "distance_to_reference", "mean")]
        row += [_value(rec, "saved", ch) for ch in CHANNELS]
        row += [_value(rec, "saturated_fraction", ch) for ch in CHANNELS]
        t.rows.append(row)
    t.notes = _notes(records, ("random",))
    return t


BOUND_ROWS = (
    ("random", "repaired default (paper.toml)", "self-adjusting", PAPER["random_bound"]),
    ("random-fixed-bound", "repaired default (paper.toml)", "fixed (κ_c1 = 0)", PAPER["fixed_bound"]),
    ("random-reading", "paper's, NOTES 8-10 readings", "self-adjusting", PAPER["random_bound"]),
    ("random-reading-fixed-bound", "paper's, NOTES 8-10 readings", "fixed (κ_c1 = 0)", PAPER["fixed_bound"]),
)


def table_bounds(records) -> Table:
    cols = [
        "Controller",
        "Bound",
        "Outcome ours",
        "failure time (s)",
        "channel",
        "reason",
        "saturated u / q / r (over the run)",
        "Outcome paper",
    ]
    t = Table(
        "bounds",
        "Fixed vs self-adjusting bound on the random-Δ scenario (Figs 9-10)",
        cols,
        formats={"failure time (s)": ".3f"},
    )
    for name, controller, label, paper in BOUND_ROWS:
        if name in records:
            rec = records[name]
            outcome, ft, ch, reason = _bound_outcome(rec)
            if outcome.startswith("completed"):
                reason = f"bound violations: {reason}"
            sat = rec["summary"]["saturated_fraction"] if rec.get("summary") else None
            sat_text = None if sat is None else " / ".join("–" if sat[c] is None else f"{sat[c]:.2%}" for c in CHANNELS)
            t.rows.append([controller, label, outcome, ft, ch, reason, sat_text, paper])
    return t


def table_literal(records) -> Table:
    cols = ["Configuration", "Outcome", "failure time (s)", "channel", "reason", "diagnosis"]
    t = Table(
        "literal", "Paper-literal configuration (models/paper-literal.toml)", cols, formats={"failure time (s)": ".3f"}
    )
    if "literal" in records:
        outcome, ft, ch, reason = _bound_outcome(records["literal"])
        if outcome.startswith("completed"):
            outcome, reason = "completed", None
        t.rows.append([records["literal"]["label"], outcome, ft, ch, reason, f"see {DIAGNOSIS}"])
    return t


def table_metrics(records) -> Table:
    """Beyond the paper: one row per run with the extra metrics (CSV: one column per channel)."""
    cols = ["Run", "Status"]
    metrics = (
        ("settling_time", ERRORS, "settling time (s)"),
        ("iae", ERRORS, "IAE"),
        ("itae", ERRORS, "ITAE"),
        ("control_energy", CHANNELS, "∫τ²"),
        ("total_variation", CHANNELS, "TV(τ)"),
    )
    for key, keys, label in metrics:
        cols += [f"{label} {k}" for k in keys]
    cols += [f"inter-event {stat} {ch} (s)" for ch in CHANNELS for stat in ("min", "median")]
    t = Table(
        "metrics",
        "Beyond the paper — every run (settling band from the scenario's metrics table)",
        cols,
        formats={c: ".4g" for c in cols[2:]},
    )
    for name, rec in records.items():
        row = [rec["label"], _status(rec)]
        for key, keys, _ in metrics:
            row += [_value(rec, key, k) for k in keys]
        for ch in CHANNELS:
            row += [_value(rec, "inter_event_time", ch, "min"), _value(rec, "inter_event_time", ch, "median")]
        t.rows.append(row)
    t.notes = _notes(records, list(records))
    return t


TABLES = (table4, table5, table6, table_random, table_bounds, table_literal, table_metrics)


def build_tables(records) -> list[Table]:
    return [make(records) for make in TABLES]


def _jsonable(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    return x


def write_outputs(out_dir, records, tables, extra=None) -> dict:
    """tables.md, one <key>.csv per table and study.json (every number)."""
    out_dir = Path(out_dir)
    md = "\n".join(t.markdown() for t in tables)
    # each named in the folder's manifest (where it has one, the CLI's) before it is written
    note(out_dir / "tables.md", KIND)
    write_text(out_dir / "tables.md", md)
    for t in tables:
        note(out_dir / f"{t.key}.csv", KIND)
        write_text(out_dir / f"{t.key}.csv", t.csv())
    doc = {"paper": PAPER, "runs": records, "tables": {t.key: t.as_dict() for t in tables}, **(extra or {})}
    doc = _jsonable(doc)
    note(out_dir / "study.json", KIND)
    write_text(out_dir / "study.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return doc


def write_figures(out_dir, records) -> str:
    """Figures through ``auv_mujoco.base.figures.write_study_figures`` if installed."""
    try:
        from ..base.figures import write_study_figures
    except ImportError:
        return "skipped (auv_mujoco.base.figures not available)"
    runs = {name: Results.load(rec["results_dir"]) for name, rec in records.items() if rec.get("results_dir")}
    try:
        # figures/ as a unit (its own manifest; named in the study's): an earlier study's figures or these
        with folder(Path(out_dir) / "figures", kind="figures", command="auv-track reproduce") as tmp:
            write_study_figures(runs, tmp)
    except Exception as err:  # figures must not lose the tables
        return f"failed: {type(err).__name__}: {err}"
    return f"written to {Path(out_dir) / 'figures'}"
