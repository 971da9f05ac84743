"""Sweeps: the Monte-Carlo machinery over a grid of scenario keys.

A grid is one or more ``KEY=VALUES`` (``controller.Tc=[2, 5, 10]``,
``actuators.limits=[[100, 120, 120], [200, 240, 240]]``,
``disturbance.scale=[0, 0.5, 1]``): VALUES is a TOML list of the values to
try (a single non-list value is a one-point axis).  Every point of the
Cartesian product is the base scenario with those keys overridden exactly
as ``--set`` would override them, so a bad key or value gives the same
:class:`~auv_mujoco.base.errors.ScenarioError`; all points are validated before
anything runs.

Each point runs ``runs_per_point`` runs: 1 means the point's scenario as it
stands (its own initial state, seed and phase, i.e. what ``auv-track run``
would do); more means Monte-Carlo draws (``auv_mujoco.studies.montecarlo``) with the
same study seed at every point -- common random numbers, so that differences
between points come from the swept values and not from the draws.

A batch never mixes points (the blocks take one set of gains; per-run
arrays are only the draws), so a sweep of many points with one run each
batches poorly: prefer several runs per point, or few points.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..base.atomic import folder
from ..base.errors import ScenarioError
from ..base.intervals import DEFAULT_LEVEL
from ..base.limits import GRID_POINTS
from ..base.tables import markdown_table
from ..engine.batch import RunSet
from ..schema.scenario import check_study_log_memory, parse_value, study_log_bytes
from . import montecarlo as mc


@dataclass(frozen=True)
class GridAxis:
    key: str
    values: tuple


def parse_axis(text: str) -> GridAxis:
    """``"controller.Tc=[2, 5, 10]"`` -> GridAxis("controller.Tc", (2, 5, 10))."""
    if "=" not in text:
        raise ScenarioError("--grid", text, "KEY=VALUES, e.g. --grid 'controller.Tc=[2, 5, 10]'")
    key, raw = text.split("=", 1)
    key = key.strip()
    path = key.split(".")
    if len(path) < 2 or not all(path):
        # apply_overrides' own message, for the grid's option
        raise ScenarioError("--grid", text, "section.key=value, e.g. controller.Tc=2")
    value = parse_value(raw.strip())
    values = tuple(value) if isinstance(value, list) else (value,)
    if not values:
        raise ScenarioError(key, value, "a non-empty list of values to sweep")
    return GridAxis(key, values)


def points(axes) -> list[dict]:
    """The Cartesian product of the axes, as {key: value} dicts (first axis slowest)."""
    if len({a.key for a in axes}) != len(axes):
        raise ScenarioError("--grid", [a.key for a in axes], "each key at most once")
    size = math.prod(len(a.values) for a in axes)  # counted before the product is built
    GRID_POINTS.check(size, "--grid", " x ".join(f"{a.key} ({len(a.values)})" for a in axes), "grid points")
    return [dict(zip((a.key for a in axes), combo)) for combo in itertools.product(*(a.values for a in axes))]


def point_scenarios(base, axes) -> list:
    """One validated scenario per grid point (the ``--set`` error on a bad one)."""
    return [base.with_overrides(list(p.items())) for p in points(axes)]


def _column(key) -> str:
    return f"grid.{key}"


@dataclass
class SweepResult:
    axes: list
    points: list  # [{key: value}]
    studies: list  # one montecarlo.Study per point
    table: list  # tidy rows, grid columns first


def run_sweep(
    base,
    axes,
    runs_per_point: int = 1,
    ranges=None,
    seed=None,
    executor=None,
    workers=None,
    chunk_size=None,
    log_every=None,
    progress=None,
    engine: str = "compiled",
    resume=None,
) -> SweepResult:
    if isinstance(runs_per_point, bool) or not isinstance(runs_per_point, int) or runs_per_point < 1:
        raise ScenarioError("--runs", runs_per_point, "an integer >= 1 (runs per grid point)")
    grid = points(axes)
    scenarios = point_scenarios(base, axes)
    need = sum(study_log_bytes(scen, runs_per_point, log_every) for scen in scenarios)
    check_study_log_memory(need, log_every)
    chunk_size = int(chunk_size or mc.DEFAULT_CHUNK)
    tasks, run_sets, owners = [], [], []
    for p, scen in enumerate(scenarios):
        if runs_per_point == 1 and ranges is None:
            runs = RunSet.nominal(scen, 1)
        else:
            runs = mc.draw_runs(scen, runs_per_point, ranges, seed if seed is not None else base.simulation.seed)
        run_sets.append(runs)
        new = mc.make_tasks(scen, runs, chunk_size, log_every, first_id=len(tasks), tag=p, engine=engine)
        tasks.extend(new)
        owners.extend([p] * len(new))
    results = mc.execute(tasks, executor, workers, progress, resume=resume)
    studies, table = [], []
    for p, scen in enumerate(scenarios):
        mine = [r for r, o in zip(results, owners) if o == p]
        study = mc.gather(scen, run_sets[p], mine, chunk_size)
        studies.append(study)
        extra = {_column(k): v for k, v in grid[p].items()}
        table.extend(mc.rows(study.runs, study.summaries, extra))
    return SweepResult(list(axes), grid, studies, table)


HEADLINE = (
    "settling_time.rho",
    "settling_time.theta",
    "settling_time.phi",
    "distance_to_reference.mean_after_tc",
    "distance_to_reference.max_after_tc",
    "distance_to_reference.settling_time",
    "max_abs_error_after_tc.rho",
    "control_energy.u",
    "saved.u",
)


def statistics(result: SweepResult) -> dict:
    """Per point: the Monte-Carlo statistics of its runs."""
    out = {"axes": {a.key: list(a.values) for a in result.axes}, "points": []}
    grid_cols = [_column(a.key) for a in result.axes]
    for p, values in enumerate(result.points):
        rows = [r for r in result.table if all(r[_column(k)] == v for k, v in values.items())]
        stats = mc.statistics(rows, exclude=grid_cols)
        out["points"].append({"values": values, **stats})
    return out


def _success_bounds(point: dict) -> str:
    bounds = point.get("success_interval")
    return f" ({100 * bounds[0]:.0f}–{100 * bounds[1]:.0f})" if bounds else ""


def markdown(stats: dict, title: str) -> str:
    keys = list(stats["axes"])
    lines = [
        f"# {title}",
        "",
        "One row per grid point; means (and p95) over the completed runs of that point; "
        f"success is the share of its runs that complete (in brackets its {100 * DEFAULT_LEVEL:g} % Wilson interval, %).",
        "",
    ]
    head = keys + ["runs", "success"] + [f"{h} mean (p95)" for h in HEADLINE]
    rows = []
    for pt in stats["points"]:
        cells = [mc._cell(pt["values"][k]) for k in keys]
        cells += [str(pt["runs"]), f"{100 * (pt['success_rate'] or 0):.1f} %{_success_bounds(pt)}"]
        for h in HEADLINE:
            m = pt["metrics"].get(h, {})
            cells.append(f"{mc._fmt(m.get('mean'))} ({mc._fmt(m.get('p95'))})" if m.get("count") else "-")
        rows.append(cells)
    lines += markdown_table(head, rows)
    return "\n".join(lines) + "\n"


def save_outputs(
    directory, result: SweepResult, stats: dict, title: str, report=None, command: str = "sweep.save_outputs"
) -> dict:
    import json
    from pathlib import Path

    out = Path(directory)
    legacy = ("runs.csv", "summary.json", "summary.md", "logs.npz")
    # the folder as a unit: an earlier sweep's or this one's, never a mix
    with folder(out, report, kind="sweep", command=command, legacy=legacy) as tmp:
        mc.write_csv(tmp / "runs.csv", result.table)
        (tmp / "summary.json").write_text(json.dumps(stats, indent=2, allow_nan=False) + "\n")
        (tmp / "summary.md").write_text(markdown(stats, title))
        paths = {"csv": out / "runs.csv", "json": out / "summary.json", "md": out / "summary.md"}
        logged = [s for s in result.studies if s.log is not None]
        if logged:
            with np.errstate(over="ignore"):
                arrays = {f"point{p}": s.log.astype(np.float32) for p, s in enumerate(result.studies)}
            np.savez_compressed(
                tmp / "logs.npz",
                **arrays,
                time=logged[0].log_samples * result.studies[0].scenario.simulation.dt,
                layout=np.array(json.dumps([list(c) for c in logged[0].layout.columns])),
            )
            paths["logs"] = out / "logs.npz"
    return paths
