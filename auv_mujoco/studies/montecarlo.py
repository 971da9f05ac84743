"""Monte-Carlo studies: random draws, chunked batches on any executor, tables and statistics.

A study of N runs draws, for run i, from ``numpy.random.default_rng([seed, i])``
(so a run's draws depend only on the study seed and its index, never on the
chunking or the worker count):

* the initial position, uniform in a box of half-width ``draw.position``
  around the scenario's ``initial.eta[0:3]``;
* the initial pitch and yaw, uniform within ``draw.pitch`` / ``draw.yaw`` of
  the scenario's;
* the initial velocities, uniform within ``draw.velocity`` of the scenario's;
* the disturbance phase (s), ``disturbance.phase + U[0, draw.phase)``
  (the paper's disturbance repeats after at most 20 pi s ~ 62.8 s);
* the seed of the model uncertainty Delta (Eq. (8)); it matters only with
  ``uncertainty.mode = "random"`` (the default scenario's Delta is the
  constant 0.1 of Table 2).

The runs are cut into chunks of ``chunk_size`` and each chunk is one
:func:`auv_mujoco.engine.batch.simulate_batch` call, submitted to a
``concurrent.futures.Executor`` (a process pool by default; a dask
``Client.get_executor()`` or any executor with ``submit`` works unchanged).
Since the chunks do not depend on the number of workers, neither do the
results.  ``docs/montecarlo.md`` has the examples.

Outputs: one tidy row per run (:func:`rows`, every summary metric of
:func:`auv_mujoco.engine.metrics.summarize` flattened to dotted columns), and
statistics (:func:`statistics`: mean, std, percentiles, success rate and the
worst case) as JSON and Markdown.
"""

from __future__ import annotations

import csv
import json
import math
import os
from concurrent.futures import BrokenExecutor, CancelledError, ProcessPoolExecutor, as_completed
from dataclasses import dataclass

import numpy as np

from ..base.atomic import folder
from ..base.errors import ScenarioError, WorkLost
from ..base.intervals import DEFAULT_LEVEL, median_interval, wilson_interval
from ..base.params import from_table, param
from ..base.tables import markdown_table
from ..engine.batch import RunSet, simulate_batch
from ..engine.metrics import json_float
from ..engine.results import column_layout
from ..engine.simulation import make_controller, simulate
from ..schema.scenario import build_scenario, check_study_log_memory, parse_value, study_log_bytes
from .resume import Store

DEFAULT_CHUNK = 500
"""Runs per batch: large enough that numpy's per-call overhead is amortised."""


@dataclass(frozen=True)
class DrawRanges:
    """Ranges of the Monte-Carlo draws (``--draw key=value``)."""

    position: float = param(2.0, ge=0, le=1e6, doc="half-width (m) of the uniform box around initial.eta[0:3]")
    pitch: float = param(0.1, ge=0, lt=1.5, doc="half-width (rad) around initial.eta[3]")
    yaw: float = param(0.5, ge=0, le=1e6, doc="half-width (rad) around initial.eta[4]")
    velocity: float = param(0.0, ge=0, doc="half-width (m/s, rad/s) around every initial.nu entry")
    phase: float = param(
        62.83185307179586,
        ge=0,
        le=1e6,
        doc="width (s) of the disturbance phase draw U[0, phase); 20 pi s is its longest period",
    )

    def check(self, prefix):
        pass


def parse_draws(items) -> DrawRanges:
    """``["position=1", "yaw=0.2"]`` -> DrawRanges (clear errors as for --set)."""
    table = {}
    for item in items or ():
        if "=" not in item:
            raise ScenarioError("--draw", item, "key=value, e.g. --draw position=1.5")
        key, text = item.split("=", 1)
        table[key.strip()] = parse_value(text.strip())
    return from_table(DrawRanges, table, "draw")


def draw_runs(
    scenario, n_runs: int, ranges: DrawRanges | None = None, seed: int | None = None, start: int = 0
) -> RunSet:
    """Runs start ... start + n_runs - 1 of a study (see the module docstring)."""
    ranges = ranges or DrawRanges()
    seed = scenario.simulation.seed if seed is None else int(seed)
    eta_nom = np.array(scenario.initial.eta, float)
    nu_nom = np.array(scenario.initial.nu, float)
    if abs(eta_nom[3]) + ranges.pitch >= math.pi / 2:
        raise ScenarioError(
            "draw.pitch",
            ranges.pitch,
            f"|initial.eta[3]| + draw.pitch < pi/2 (Assumption 4); initial pitch {eta_nom[3]}",
        )
    eta0 = np.empty((n_runs, 5))
    nu0 = np.empty((n_runs, 5))
    seeds = np.empty(n_runs, dtype=np.int64)
    phase = np.empty(n_runs)
    for j in range(n_runs):
        rng = np.random.default_rng([seed, start + j])
        u = rng.random(11)
        eta0[j, :3] = eta_nom[:3] + ranges.position * (2.0 * u[:3] - 1.0)
        eta0[j, 3] = eta_nom[3] + ranges.pitch * (2.0 * u[3] - 1.0)
        eta0[j, 4] = eta_nom[4] + ranges.yaw * (2.0 * u[4] - 1.0)
        nu0[j] = nu_nom + ranges.velocity * (2.0 * u[5:10] - 1.0)
        phase[j] = float(scenario.disturbance.phase) + ranges.phase * u[10]
        seeds[j] = int(rng.integers(0, 2**31 - 1))
    return RunSet(eta0, nu0, seeds, phase, np.arange(start, start + n_runs))


# ---------------------------------------------------------------- execution
def run_chunk(task: dict, progress=None) -> dict:
    """One batch; a plain function of plain data, so any executor can ship it.
    ``progress(k, n)`` (in-process only) follows its samples."""
    scenario = build_scenario(task["scenario"], source=task.get("source", "<montecarlo>"))
    runs = RunSet(*(np.asarray(task["runs"][k]) for k in ("eta0", "nu0", "seed", "phase", "index")))
    if runs.n == 1:
        return _run_single(task, scenario, runs, progress)
    batch = simulate_batch(
        scenario, runs, log_every=task.get("log_every"), progress=progress, engine=task.get("engine", "compiled")
    )
    return {
        "id": task["id"],
        "summaries": batch.summaries,
        "index": runs.index,
        "log": batch.log,
        "log_samples": batch.log_samples,
        "done": batch.done,
        "wall_time_s": batch.wall_time_s,
    }


def _run_single(task, scenario, runs, progress):
    """A chunk of one run: its full log summarised by ``summarize`` (as ``auv-track run`` does)."""
    results = simulate(runs.member_scenario(scenario, 0), progress=progress, engine=task.get("engine", "compiled"))
    every = task.get("log_every")
    log = samples = None
    if every is not None:
        samples = np.arange(0, scenario.simulation.n_steps + 1, int(every))
        log = np.zeros((samples.size, results.layout.width, 1))
        kept = results.log[:: int(every)]
        log[: kept.shape[0], :, 0] = kept
    return {
        "id": task["id"],
        "summaries": [results.summary()],
        "index": runs.index,
        "log": log,
        "log_samples": samples,
        "done": np.array([results.samples]),
        "wall_time_s": results.wall_time_s,
    }


def make_tasks(
    scenario, runs: RunSet, chunk_size: int, log_every=None, first_id: int = 0, tag=None, engine: str = "compiled"
) -> list:
    raw = scenario.to_dict()
    tasks = []
    for k, lo in enumerate(range(0, runs.n, chunk_size)):
        part = runs.take(slice(lo, lo + chunk_size))
        tasks.append(
            {
                "id": first_id + k,
                "scenario": raw,
                "source": scenario.source,
                "log_every": log_every,
                "tag": tag,
                "engine": engine,
                "runs": {
                    "eta0": part.eta0,
                    "nu0": part.nu0,
                    "seed": part.seed,
                    "phase": part.phase,
                    "index": part.index,
                },
            }
        )
    return tasks


def _chunk_runs(task) -> int:
    return len(task["runs"]["seed"])


def execute(tasks, executor=None, workers: int | None = None, progress=None, work=None, size=None, resume=None) -> list:
    """Run the chunks; return their results in task order.

    ``executor``: any ``concurrent.futures.Executor`` (not shut down here).
    Without one: in this process for ``workers = 1``, else a
    ``ProcessPoolExecutor(workers)`` (default: one per CPU, at most one per
    chunk).  ``progress(done_runs, total_runs)`` is called as chunks finish.
    ``work(task, progress)`` runs one chunk (default :func:`run_chunk`; a
    module-level function, so that a process pool can ship it) and
    ``size(task)`` counts its runs (default: its ``runs.seed``).
    ``resume``: a folder where each finished chunk is kept (``resume.Store``) and found again by a rerun;
    a lost worker or scheduler, or an interrupt, raises :class:`~auv_mujoco.studies.resume.WorkLost`
    saying how many chunks are kept there.
    """
    work = work or run_chunk
    size = size or _chunk_runs
    store = resume if isinstance(resume, Store) else Store(resume)
    total = sum(size(t) for t in tasks)
    results: list = [store.load(task) for task in tasks]  # the chunks a stopped run of the same study finished
    done = sum(size(t) for t, r in zip(tasks, results) if r is not None)
    todo = [i for i, r in enumerate(results) if r is None]
    if progress is not None:
        progress(done, total)

    def lost(why: str):
        finished = sum(r is not None for r in results)
        return WorkLost(why, finished, len(tasks), store.folder if finished else None)

    if executor is None:
        workers = workers or min(os.cpu_count() or 1, max(1, len(todo)))
        if workers == 1 or len(todo) <= 1:
            try:
                for i in todo:
                    task = tasks[i]
                    runs = size(task)
                    inner = None
                    if progress is not None:

                        def inner(k, n, _base=done, _size=runs):
                            progress(_base + (_size * k) // n, total)

                    results[i] = store.keep(task, work(task, inner))
                    done += runs
                    if progress is not None:
                        progress(done, total)
            except KeyboardInterrupt:
                if store.folder is not None and any(r is not None for r in results):
                    raise lost("interrupted") from None
                raise
            store.clear()
            return results
        with ProcessPoolExecutor(max_workers=workers) as pool:
            return execute(tasks, pool, progress=progress, work=work, size=size, resume=store)
    futures = {executor.submit(work, tasks[i]): i for i in todo}
    try:
        for future in as_completed(futures):
            i = futures[future]
            results[i] = store.keep(tasks[i], future.result())
            done += size(tasks[i])
            if progress is not None:
                progress(done, total)
    except (BrokenExecutor, CancelledError, WorkLost) as err:  # a worker, or the scheduler, is gone
        for future in futures:
            future.cancel()
        why = err.why if isinstance(err, WorkLost) else f"a worker was lost ({type(err).__name__}: {err})"
        raise lost(why) from None
    except KeyboardInterrupt:
        for future in futures:
            future.cancel()
        if store.folder is not None and any(r is not None for r in results):
            raise lost("interrupted") from None
        raise
    except Exception as err:
        if type(err).__name__ == "KilledWorker":  # dask's: the task's workers died (its module is optional)
            for future in futures:
                future.cancel()
            raise lost(f"the workers running a chunk died ({err})") from None
        raise
    store.clear()
    return results


@dataclass
class Study:
    """A finished Monte-Carlo study (or one sweep point's runs)."""

    scenario: object
    runs: RunSet
    summaries: list
    chunk_size: int
    log: np.ndarray | None = None  # (N, n_logged, width), NaN after a run's failure
    log_samples: np.ndarray | None = None
    layout: object = None
    wall_time_s: float = 0.0


def gather(scenario, runs: RunSet, results: list, chunk_size: int) -> Study:
    summaries = [s for r in results for s in r["summaries"]]
    log = None
    if results and results[0]["log"] is not None:
        first = results[0]["log"]
        log = np.empty((len(summaries), first.shape[0], first.shape[1]))  # (runs, samples, width)
        lo = 0
        for r in results:
            hi = lo + r["log"].shape[2]
            log[lo:hi] = np.moveaxis(r["log"], 2, 0)
            # a failed run's rows past its last logged sample are masked
            log[lo:hi][r["log_samples"][None, :] >= r["done"][:, None]] = np.nan
            r["log"] = None  # let the chunk's copy go
            lo = hi
    layout = column_layout(make_controller(scenario).DIAGNOSTICS) if log is not None else None
    return Study(
        scenario,
        runs,
        summaries,
        chunk_size,
        log,
        results[0]["log_samples"] if log is not None else None,
        layout,
        sum(r["wall_time_s"] for r in results),
    )


def run_montecarlo(
    scenario,
    n_runs: int,
    ranges: DrawRanges | None = None,
    seed: int | None = None,
    executor=None,
    workers: int | None = None,
    chunk_size: int | None = None,
    log_every: int | None = None,
    progress=None,
    engine: str = "compiled",
    resume=None,
) -> Study:
    """N random runs of ``scenario`` (draws per the module docstring); ``engine``
    as for ``simulation.simulate``; ``resume``: a folder that keeps the finished chunks (:func:`execute`)."""
    if isinstance(n_runs, bool) or not isinstance(n_runs, int) or n_runs < 1:
        raise ScenarioError("--runs", n_runs, "an integer >= 1")
    chunk_size = int(chunk_size or DEFAULT_CHUNK)
    if chunk_size < 1:
        raise ScenarioError("--chunk", chunk_size, "an integer >= 1")
    check_study_log_memory(study_log_bytes(scenario, n_runs, log_every), log_every)
    runs = draw_runs(scenario, n_runs, ranges, seed)
    tasks = make_tasks(scenario, runs, chunk_size, log_every, engine=engine)
    results = execute(tasks, executor, workers, progress, resume=resume)
    return gather(scenario, runs, results, chunk_size)


# ---------------------------------------------------------------- tables
RUN_COLUMNS = (
    "run",
    "seed",
    "phase",
    "eta0.x",
    "eta0.y",
    "eta0.z",
    "eta0.theta",
    "eta0.psi",
    "nu0.u",
    "nu0.v",
    "nu0.w",
    "nu0.q",
    "nu0.r",
)
SKIP = ("settle_band", "plant", "wall_time_s")  # constants of the study or of the machine


def flatten(d: dict, prefix: str = "") -> dict:
    """A run's summary as one level of ``a.b.c`` keys, the columns of runs.csv.

    Written here, not taken from a library: pandas.json_normalize(sep=".") flattens the same way but would
    make pandas (an optional extra) a dependency of every Monte-Carlo worker for a dozen lines, and the
    two rules that matter are the study's own: the constants of the study (``SKIP``) are left out, and a
    completed run's failure is written as null columns, so that every row has the same columns.
    """
    out = {}
    for k, v in d.items():
        if k in SKIP and not prefix:
            continue
        key = f"{prefix}{k}"
        if k == "failure" and not prefix:
            v = v or {"time": None, "channel": None, "reason": None}
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def rows(runs: RunSet, summaries: list, extra: dict | None = None) -> list[dict]:
    """One dict per run: ``extra`` columns (sweep values), the draws, every metric."""
    out = []
    for j, s in enumerate(summaries):
        row = dict(extra or {})
        row.update(
            zip(
                RUN_COLUMNS,
                [int(runs.index[j]), int(runs.seed[j]), float(runs.phase[j])]
                + [float(x) for x in runs.eta0[j]]
                + [float(x) for x in runs.nu0[j]],
            )
        )
        row.update(flatten(s))
        out.append(row)
    return out


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return json.dumps(list(v))
    return str(v)


def write_csv(path, table: list[dict]) -> None:
    columns = list(table[0]) if table else []
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for row in table:
            w.writerow([_cell(row.get(c)) for c in columns])


PERCENTILES = (5, 25, 50, 75, 95)
WORST_KEY = "distance_to_reference.max_after_tc"
"""The worst completed run is the one farthest from p_h after T_c."""


def numeric_columns(table: list[dict], exclude=()) -> list[str]:
    cols = []
    for c in table[0] if table else {}:
        if c in RUN_COLUMNS or c in exclude or c == "completed" or c.startswith("failure."):
            continue
        vals = [r[c] for r in table if r[c] is not None]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            cols.append(c)
    return cols


def statistics(table: list[dict], exclude=()) -> dict:
    """Success rate (with its Wilson interval), failures, and per metric (over
    the completed runs, nulls left out): count, mean, std (ddof 1), min,
    percentiles, max, the run that holds the max, and an order-statistic
    interval for the median; plus the worst completed run (``WORST_KEY``).
    The intervals (level ``interval_level``) bound the quantity over the
    distribution the runs are drawn from (:mod:`auv_mujoco.base.intervals`)."""
    n = len(table)
    completed = [r for r in table if r["completed"]]
    by_channel = {}
    for r in table:
        if not r["completed"]:
            by_channel[r["failure.channel"]] = by_channel.get(r["failure.channel"], 0) + 1
    fail_times = [r["failure.time"] for r in table if not r["completed"]]
    metrics = {}
    for c in numeric_columns(table, exclude):
        pairs = [(r[c], r["run"]) for r in completed if r[c] is not None]
        if not pairs:
            metrics[c] = {"count": 0}
            continue
        x = np.array([p[0] for p in pairs], float)
        imax = int(np.argmax(x))
        entry = {
            "count": int(x.size),
            "mean": float(x.mean()),
            "std": float(x.std(ddof=1)) if x.size > 1 else None,
            "min": float(x.min()),
        }
        entry.update({f"p{q}": float(np.percentile(x, q)) for q in PERCENTILES})
        entry.update({"max": float(x.max()), "max_run": int(pairs[imax][1])})
        # the median of the distribution the runs sample, not of these runs: null if too few runs
        entry["p50_interval"] = [json_float(b) for b in median_interval(x, DEFAULT_LEVEL)]
        metrics[c] = entry
    worst = None
    cand = [r for r in completed if r.get(WORST_KEY) is not None]
    if cand:
        w = max(cand, key=lambda r: r[WORST_KEY])
        worst = {
            k: w[k]
            for k in RUN_COLUMNS
            + (WORST_KEY, "max_abs_error_after_tc.rho", "max_abs_error_after_tc.theta", "max_abs_error_after_tc.phi")
            if k in w
        }
    return {
        "runs": n,
        "completed": len(completed),
        "success_rate": len(completed) / n if n else None,
        # Wilson's interval for the probability that a start of the study's distribution completes
        "success_interval": list(wilson_interval(len(completed), n, DEFAULT_LEVEL)) if n else None,
        "interval_level": DEFAULT_LEVEL,
        "failures_by_channel": by_channel,
        "failure_time": (
            {"min": float(min(fail_times)), "median": float(np.median(fail_times)), "max": float(max(fail_times))}
            if fail_times
            else None
        ),
        "worst_case": worst,
        "metrics": metrics,
    }


def _fmt(x):
    if x is None:
        return "-"
    if isinstance(x, int):
        return str(x)
    return f"{x:.4g}"


def _range(bounds) -> str:
    """'low – high' of an interval; '-' where it is missing or unbounded (too few runs)."""
    if not bounds or any(b is None for b in bounds):
        return "-"
    return f"{_fmt(bounds[0])} – {_fmt(bounds[1])}"


def _interval_note(stats: dict) -> str:
    bounds = stats.get("success_interval")
    if not bounds:
        return ""
    level = 100 * stats.get("interval_level", DEFAULT_LEVEL)
    return f"; {level:g} % interval {100 * bounds[0]:.1f} – {100 * bounds[1]:.1f} %"


def markdown(stats: dict, title: str) -> str:
    lines = [f"# {title}", ""]
    lines.append(
        f"- runs: {stats['runs']}; completed: {stats['completed']} "
        f"(success rate {100 * (stats['success_rate'] or 0):.1f} %{_interval_note(stats)})"
    )
    if stats["failures_by_channel"]:
        fails = ", ".join(f"{ch}: {k}" for ch, k in sorted(stats["failures_by_channel"].items()))
        ft = stats["failure_time"]
        lines.append(
            f"- failures by channel: {fails}; failure time min {ft['min']:.4g} s, "
            f"median {ft['median']:.4g} s, max {ft['max']:.4g} s"
        )
    w = stats["worst_case"]
    if w:
        lines.append(
            f"- worst completed run (largest {WORST_KEY}): run {w['run']} (seed {w['seed']}), "
            f"{WORST_KEY} = {_fmt(w[WORST_KEY])} m"
        )
    lines.append("")
    lines.append("Statistics over the completed runs (a metric that is null for a run is left out of its count).")
    lines.append("")
    level = f"{100 * stats.get('interval_level', DEFAULT_LEVEL):g} %"
    lines.append(f"The p50 interval bounds the median of the distribution the runs sample ({level}; order statistics).")
    lines.append("")
    head = (
        ["metric", "n", "mean", "std", "min"]
        + [f"p{q}" for q in PERCENTILES]
        + [f"p50 {level} interval", "max", "max run"]
    )
    cells = []
    for name, m in stats["metrics"].items():
        if not m.get("count"):
            cells.append([name, "0"] + ["-"] * (len(head) - 2))
            continue
        vals = [m["count"], m["mean"], m["std"], m["min"]] + [m[f"p{q}"] for q in PERCENTILES]
        cells.append(
            [name] + [_fmt(v) for v in vals] + [_range(m.get("p50_interval")), _fmt(m["max"]), _fmt(m["max_run"])]
        )
    lines += markdown_table(head, cells)
    return "\n".join(lines) + "\n"


def initial_geometry(row, scenario) -> tuple[float, float, float]:
    """A run's start (a row of :func:`rows`) against p_h(0): the distance |p(0) - p_h(0)|, the along-track
    offset s(0) (> 0 ahead of p_h) and the angle between the nose and p_h(0) - p(0)."""
    ref = scenario.reference.sample(0.0)
    p = np.array([row["eta0.x"], row["eta0.y"], row["eta0.z"]], float)
    e = np.array(ref.p) - p
    t = np.array(ref.dp) / np.linalg.norm(ref.dp)
    th, ps = row["eta0.theta"], row["eta0.psi"]
    nose = np.array([math.cos(ps) * math.cos(th), math.sin(ps) * math.cos(th), -math.sin(th)])
    dist = float(np.linalg.norm(e))
    angle = float(math.acos(max(-1.0, min(1.0, float(nose @ e) / dist)))) if dist > 0 else 0.0
    return dist, float(-e @ t), angle


GEOMETRY_LABELS = (
    "initial distance |p(0) - p_h(0)| (m)",
    "initial along-track offset s(0) (m)",
    "initial angle between the nose and p_h(0) (rad)",
)


def distance_settled(row, Tc: float) -> bool:
    """The envelope's distance criterion (acceptance): the run completed and stays within the distance band
    of p_h from 2 T_c on."""
    t = row["distance_to_reference.settling_time"]
    return bool(row["completed"]) and t is not None and t <= 2.0 * Tc


def study_figures(directory, table, scenario, title: str) -> list:
    """The Monte-Carlo figures (base/figures.py): ``settling_time.png``, the histogram and ECDF of the
    distance-settling time, and ``success_geometry.png``, the distance criterion against the start."""
    from ..base import figures
    from ..engine.metrics import scenario_tc

    if not table:
        return []
    Tc = scenario_tc(scenario.to_dict())
    times = [r["distance_to_reference.settling_time"] if r["completed"] else None for r in table]
    band = scenario.metrics.distance_band
    written = figures.settling_distribution(
        {"": (times, Tc)},
        directory,
        scenario.simulation.duration,
        what=f"time from which |p - p_h| <= {band:g} m (s)",
        title=title,
    )
    geometry = np.array([initial_geometry(r, scenario) for r in table], float).reshape(-1, 3)
    written += figures.success_by_geometry(
        dict(zip(GEOMETRY_LABELS, geometry.T)),
        {"": [distance_settled(r, Tc) for r in table]},
        directory,
        what=f"within {band:g} m from 2 T_c on",
        title=title,
    )
    return written


def save_outputs(
    directory,
    table,
    stats,
    title,
    log=None,
    log_samples=None,
    layout=None,
    dt=None,
    report=None,
    scenario=None,
    command: str = "montecarlo.save_outputs",
) -> dict:
    """runs.csv, summary.json, summary.md (and logs.npz if a log was kept; the figures of
    :func:`study_figures` if ``scenario`` is given)."""
    from pathlib import Path

    out = Path(directory)
    legacy = ("runs.csv", "summary.json", "summary.md", "logs.npz")
    # the folder as a unit: an earlier study's or this one's, never a mix
    with folder(out, report, kind="montecarlo", command=command, legacy=legacy) as tmp:
        write_csv(tmp / "runs.csv", table)
        (tmp / "summary.json").write_text(json.dumps(stats, indent=2, allow_nan=False) + "\n")
        (tmp / "summary.md").write_text(markdown(stats, title) if "metrics" in stats else stats.get("markdown", ""))
        paths = {"csv": out / "runs.csv", "json": out / "summary.json", "md": out / "summary.md"}
        if scenario is not None:
            for f in study_figures(tmp, table, scenario, title):
                paths[f.stem] = out / f.name
        if log is not None:
            with np.errstate(over="ignore"):  # beyond float32 (a run blowing up) -> inf
                log32 = log.astype(np.float32)
            np.savez_compressed(
                tmp / "logs.npz",
                log=log32,
                samples=log_samples,
                time=log_samples * dt,
                layout=np.array(json.dumps([list(c) for c in layout.columns])),
            )
            paths["logs"] = out / "logs.npz"
    return paths
