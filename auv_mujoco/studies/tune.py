"""Gains tuned by a real optimiser on a set of envelope starts (``auv-track tune``, ``docs/tune.md``).

A tune is an optuna study.  Its three inputs, each validated before anything runs (bad input is a
:class:`~auv_mujoco.base.errors.ScenarioError` naming the key, exit 2):

* the **search space** (:func:`parse_space`), a TOML table of scenario keys, each with a range and a
  scale: ``"controller.Tc" = {low = 2, high = 8}``, ``"controller.lambda1[0]" = {low = 0.1, high = 2,
  scale = "log"}``.  ``key[i]`` is one element of a list; a list key without an index sets every element
  to the one sampled value.  Both ends of every range are built into the scenario, so a range the
  scenario's own validation refuses is refused here, naming the space key and what the scenario allows;
* the **objective** (:class:`Objective`), a weighted sum or a multi-objective (``mode = "pareto"``) of
  the per-run metrics of :data:`METRICS` (``distance``, ``itae``, ``transmissions``, ``saturated``,
  ``energy``; ``itae.rho`` etc. for one channel), taken over the starts as a mean, a CVaR (the mean of
  the worst ``cvar_level`` share of them) or the worst case; with ``cases`` (a list of override tables,
  e.g. ``[{}, {"current.speed" = 0.3}]``) every trial runs every start once per case, and the aggregate is
  taken over all of those runs (the mean is then the mean of the cases' means);
* the **starts**: ``n_starts`` Monte-Carlo starts of ``montecarlo.draw_runs`` (indices 0 ... n - 1 of
  the draw seed); the held-out check uses the next ``n_holdout`` indices of the same draws, which the
  tuning never saw.

Each trial is one compiled batch (``montecarlo.run_chunk``: all starts of the trial's scenario in one
``simulate_batch``), a plain function of plain data handed to an executor (a process pool, or dask).
Trials go in generations of ``batch`` (independent of the worker count): all of a generation are asked,
run in parallel, told as they finish; the next generation's sampler is seeded from (seed, trials so far).
So the trials depend on the seed and ``batch`` alone, not on the executor or the number of workers.

Storage is optuna's RDB storage (SQLite under the output folder, or any SQLAlchemy URL).  The study
stores its configuration; rerunning the same tune resumes it: a trial left running by a killed process
is run again with the parameters it was given (and told, so it stays one trial), finished trials are
kept, and the remaining generations follow as in an uninterrupted tune.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
import re
import time
import warnings
from concurrent.futures import Executor, Future, as_completed
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..base.errors import ScenarioError
from ..base.params import nearest
from ..schema.scenario import apply_overrides, build_scenario, raw_controller_alone
from . import montecarlo as mc

SCALES = ("linear", "log")
SAMPLERS = ("auto", "cmaes", "tpe", "random")
AGGREGATES = ("mean", "cvar", "worst")
MODES = ("weighted", "pareto")
SPACE_KEYS = ("low", "high", "scale")
OBJECTIVE_KEYS = ("weights", "mode", "aggregate", "cvar_level", "failure_penalty", "no_worse", "cases", "constraints")
CHANNEL_KEYS = {"itae": ("rho", "theta", "phi"), "transmissions": ("u", "q", "r"), "saturated": ("u", "q", "r")}
CHANNEL_KEYS["energy"] = CHANNEL_KEYS["transmissions"]
DISTANCE_KEYS = ("mean", "mean_after_tc", "max_after_tc")
DEFAULT_BATCH = 8
"""Trials per generation: CMA-ES's population (4 + 3 ln n is 7-10 for 3-30 parameters) and what two to
eight workers keep busy; the trials depend on it, not on --workers."""
DEFAULT_FAILURE_PENALTY = 1.0e4
"""The value every metric of a run that stopped takes: above any completed run's (mean distance ~ 1 m,
ITAE ~ 10^2 over 40 s), so that the optimiser first removes stops, then tracks."""
DEFAULT_CVAR_LEVEL = 0.2
"""CVaR over the worst 20 % of the starts: 10 of 50, enough to be a mean, few enough to be the tail."""


def _metric(summary: dict, name: str) -> float:
    """One metric of one run's summary (``metrics.summarize``): see :data:`METRICS`."""
    base, _, part = name.partition(".")
    if base == "distance":
        return float(summary["distance_to_reference"][part or "mean"])
    if base == "itae":
        values = summary["itae"]
    elif base == "energy":
        values = summary["control_energy"]
    elif base == "saturated":
        values = summary["saturated_fraction"]
    elif base == "transmissions":  # the share of samples that transmitted: 1 - saved
        values = {k: 1.0 - v for k, v in summary["saved"].items()}
    else:
        raise KeyError(name)
    if part:
        return float(values[part])
    if base in ("saturated", "transmissions"):
        return float(np.mean([values[k] for k in values]))
    return float(sum(values[k] for k in values))


METRICS = {
    "distance": "mean distance |p - p_h| (m); distance.mean_after_tc, distance.max_after_tc",
    "itae": "ITAE summed over rho, theta, phi (itae.rho: one channel)",
    "transmissions": "share of samples that transmit (1 - saved), mean over u, q, r (transmissions.u: one)",
    "saturated": "saturated share of samples, mean over u, q, r (saturated.r: one channel)",
    "energy": "control energy integral of tau^2, summed over u, q, r (energy.u: one channel)",
}


def check_metric(name, field_name: str) -> str:
    if not isinstance(name, str):
        raise ScenarioError(field_name, name, "a metric name: " + ", ".join(METRICS))
    base, dot, part = name.partition(".")
    if base not in METRICS:
        raise ScenarioError(field_name, name, "one of " + ", ".join(METRICS) + nearest(base, METRICS))
    if dot:
        parts = DISTANCE_KEYS if base == "distance" else CHANNEL_KEYS[base]
        if part not in parts:
            raise ScenarioError(field_name, name, f"{base}.<one of {', '.join(parts)}>")
    return name


# ---------------------------------------------------------------- the search space
_KEY = re.compile(r"^([A-Za-z_][\w.]*?)(?:\[(\d+)\])?$")


@dataclass(frozen=True)
class Dimension:
    """One tuned scenario key: ``path`` into the scenario dict, an optional list ``index``, the range."""

    key: str
    path: tuple
    index: int | None
    low: float
    high: float
    scale: str = "linear"

    @property
    def log(self) -> bool:
        return self.scale == "log"


def _node(raw: dict, path, key):
    node = raw
    for i, part in enumerate(path):
        if not isinstance(node, dict) or part not in node:
            here = node if isinstance(node, dict) else {}
            raise ScenarioError(
                f"space.{key}",
                key,
                f"a key of the scenario ({'.'.join(path[:i]) or 'top level'} has no {part!r}"
                f"{nearest(part, here) if here else ''})",
            )
        node = node[part]
    return node


def set_value(raw: dict, dim: Dimension, value: float) -> None:
    """raw[path] = value (or its element ``index``; a list without an index: every element)."""
    parent = _node(raw, dim.path[:-1], dim.key)
    leaf = dim.path[-1]
    current = parent[leaf]
    if dim.index is not None:
        current = list(current)
        current[dim.index] = value
        parent[leaf] = current
    elif isinstance(current, (list, tuple)):
        parent[leaf] = [value] * len(current)
    else:
        parent[leaf] = value


def parse_space(table, scenario) -> list[Dimension]:
    """Validate a ``[space]`` table against ``scenario`` (module docstring); the dimensions, in key order."""
    if not isinstance(table, dict) or not table:
        raise ScenarioError("space", table, 'a table of scenario keys, e.g. "controller.Tc" = {low = 2, high = 8}')
    raw = scenario.to_dict()
    dims = []
    for key, spec in table.items():
        m = _KEY.match(key)
        if m is None:
            raise ScenarioError(f"space.{key}", key, "section.key or section.key[i], e.g. controller.lambda1[0]")
        path = tuple(m.group(1).split("."))
        index = None if m.group(2) is None else int(m.group(2))
        if len(path) < 2:
            raise ScenarioError(f"space.{key}", key, "section.key, e.g. controller.Tc")
        if path[0] in ("reference", "simulation"):
            raise ScenarioError(
                f"space.{key}", key, "a key outside [reference] and [simulation] (the task, not a gain)"
            )
        value = _node(raw, path, key)
        if isinstance(value, (list, tuple)):
            if index is not None and not 0 <= index < len(value):
                raise ScenarioError(
                    f"space.{key}", key, f"an index 0 ... {len(value) - 1} ({'.'.join(path)} has {len(value)})"
                )
            items = [value[index]] if index is not None else list(value)
        elif index is not None:
            raise ScenarioError(f"space.{key}", key, f"no index: {'.'.join(path)} is not a list")
        else:
            items = [value]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in items):
            raise ScenarioError(f"space.{key}", key, f"a numeric key ({'.'.join(path)} = {value!r})")
        if not isinstance(spec, dict):
            raise ScenarioError(f"space.{key}", spec, "a table {low = ..., high = ..., scale = 'linear' | 'log'}")
        for k in spec:
            if k not in SPACE_KEYS:
                raise ScenarioError(f"space.{key}.{k}", spec[k], "unknown key" + nearest(k, SPACE_KEYS))
        for k in ("low", "high"):
            v = spec.get(k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ScenarioError(f"space.{key}.{k}", v, "a finite number")
        low, high = float(spec["low"]), float(spec["high"])
        if not low < high:
            raise ScenarioError(f"space.{key}.high", high, f"greater than low = {low}")
        scale = spec.get("scale", "linear")
        if scale not in SCALES:
            raise ScenarioError(f"space.{key}.scale", scale, "one of " + ", ".join(SCALES))
        if scale == "log" and not low > 0:
            raise ScenarioError(f"space.{key}.low", low, "> 0 (a log scale)")
        dims.append(Dimension(key, path, index, low, high, scale))
    for dim in dims:  # the scenario's own validation, at both ends of every range
        others = [d for d in dims if d is not dim]
        for end, v in (("low", dim.low), ("high", dim.high)):
            _check_end(raw, dim, end, v, others)
    return dims


def _check_end(raw, dim: Dimension, end: str, value: float, others) -> None:
    """Refuse a range end the scenario refuses with the other tuned keys as they are, at their lows and at
    their highs: keys that constrain each other (trigger.j and j_bar) may make some points invalid, which
    the tune then records as refused trials; a value invalid whatever the others are is bad input."""
    first = None
    for context in (None, "low", "high"):
        trial = copy.deepcopy(raw)
        for other in others if context else ():
            set_value(trial, other, other.low if context == "low" else other.high)
        set_value(trial, dim, value)
        try:
            build_scenario(trial, source="<space>")
            return
        except ScenarioError as err:
            first = first or err
    assert first is not None
    raise ScenarioError(
        f"space.{dim.key}.{end}", value, f"a value the scenario takes ({first.field}: {first.allowed})"
    ) from None


def given_params(raw: dict, dims) -> dict | None:
    """The scenario's own value of every dimension (a list key without an index: its one shared value), or
    None if one lies outside its range or a list key's elements differ (then there is no such point)."""
    out = {}
    for dim in dims:
        value = _node(raw, dim.path, dim.key)
        if isinstance(value, (list, tuple)):
            items = [value[dim.index]] if dim.index is not None else list(value)
            if any(v != items[0] for v in items):
                return None
            value = items[0]
        if not dim.low <= float(value) <= dim.high:
            return None
        out[dim.key] = float(value)
    return out


def apply_params(raw: dict, dims, params: dict) -> dict:
    """A copy of the scenario dict with each dimension set to ``params[key]``."""
    out = copy.deepcopy(raw)
    for dim in dims:
        set_value(out, dim, float(params[dim.key]))
    return out


# ---------------------------------------------------------------- the objective
@dataclass(frozen=True)
class Objective:
    """What a trial scores (module docstring); ``weights`` maps metrics to weights, in order."""

    weights: tuple = (("distance", 1.0),)
    mode: str = "weighted"
    aggregate: str = "mean"
    cvar_level: float = DEFAULT_CVAR_LEVEL
    failure_penalty: float = DEFAULT_FAILURE_PENALTY
    no_worse: tuple = ()  # metrics the tuned trial may not do worse in than the scenario as given
    cases: tuple = ()  # override sets ((key, value), ...) each start runs under (empty: the scenario as given)
    # metrics whose aggregate may not exceed a reference's (TuneConfig.bounds): the sampler learns them
    # (optuna's constrained TPE) and the tuned trial is the best that meets them
    constraints: tuple = ()

    @property
    def metrics(self) -> tuple:
        return tuple(name for name, _ in self.weights)

    @property
    def n_values(self) -> int:
        return 1 if self.mode == "weighted" else len(self.weights)

    def table(self) -> dict:
        """What the trials depend on (``no_worse`` only picks the tuned one among them); ``cases`` only
        when there are some, so that a study stored before they existed resumes."""
        out = {
            "weights": dict(self.weights),
            "mode": self.mode,
            "aggregate": self.aggregate,
            "cvar_level": self.cvar_level,
            "failure_penalty": self.failure_penalty,
        }
        if self.cases:
            out["cases"] = [dict(case) for case in self.cases]
        if self.constraints:
            out["constraints"] = list(self.constraints)
        return out

    def case_scenarios(self, raw: dict) -> list[dict]:
        """The scenario ``raw`` once per case, the case's overrides applied (no cases: ``[raw]``)."""
        if not self.cases:
            return [raw]
        out = []
        for case in self.cases:
            r = copy.deepcopy(raw)
            apply_overrides(r, list(case))
            out.append(r)
        return out

    def per_run(self, summaries, metrics=None) -> np.ndarray:
        """(runs, metrics): every run's metrics (default the objective's); a stopped run's are the failure penalty."""
        metrics = self.metrics if metrics is None else tuple(metrics)
        out = np.empty((len(summaries), len(metrics)))
        for r, s in enumerate(summaries):
            for j, name in enumerate(metrics):
                value = _metric(s, name) if s["completed"] else None
                out[r, j] = self.failure_penalty if value is None or not math.isfinite(value) else value
        return out

    def reduce(self, x: np.ndarray) -> float:
        """The aggregate of per-start values ``x``."""
        if self.aggregate == "mean":
            return float(np.mean(x))
        if self.aggregate == "worst":
            return float(np.max(x))
        k = max(1, int(math.ceil(self.cvar_level * x.size)))  # the mean of the k worst
        return float(np.mean(np.sort(x)[-k:]))

    def weighted(self, per_run: np.ndarray) -> np.ndarray:
        return per_run @ np.array([w for _, w in self.weights])

    def values(self, summaries) -> tuple[list, dict]:
        """The trial's objective value(s) and its per-metric means, aggregates and stops."""
        per_run = self.per_run(summaries)
        if self.mode == "weighted":
            values = [self.reduce(self.weighted(per_run))]
        else:
            values = [self.reduce(per_run[:, j]) for j in range(per_run.shape[1])]
        completed = [s["completed"] for s in summaries]
        aggregate = {m: self.reduce(per_run[:, j]) for j, m in enumerate(self.metrics)}
        extra = [m for m in self.constraints if m not in aggregate]
        if extra:  # a constraint's aggregate counts stops as the objective's metrics do (failure_penalty)
            per_extra = self.per_run(summaries, extra)
            aggregate.update({m: self.reduce(per_extra[:, j]) for j, m in enumerate(extra)})
        attrs = {
            "stops": int(len(completed) - sum(completed)),
            "mean": {m: _mean_completed(summaries, m) for m in ALL_METRICS},
            "aggregate": aggregate,
        }
        return values, attrs


ALL_METRICS = ("distance", "itae", "transmissions", "saturated", "energy")


def _mean_completed(summaries, name) -> float | None:
    vals = [_metric(s, name) for s in summaries if s["completed"]]
    vals = [v for v in vals if v is not None and math.isfinite(v)]
    return float(np.mean(vals)) if vals else None


def _flatten(table: dict, prefix: str = ""):
    """A TOML table back to (dotted key, value) pairs: TOML reads ``itae.rho = 1`` as ``{itae = {rho = 1}}``
    and ``{current.speed = 0.3}`` as nested tables, a quoted ``{"current.speed" = 0.3}`` as one dotted key;
    each is the dotted name (a metric's, or a case's override key)."""
    for name, value in table.items():
        if isinstance(value, dict):
            yield from _flatten(value, f"{prefix}{name}.")
        else:
            yield f"{prefix}{name}", value


def parse_objective(table) -> Objective:
    """Validate an ``[objective]`` table (an empty or missing one: mean distance to p_h)."""
    if table is None:
        return Objective()
    if not isinstance(table, dict):
        raise ScenarioError("objective", table, "a table {weights = {distance = 1.0}, aggregate = 'mean', ...}")
    for k in table:
        if k not in OBJECTIVE_KEYS:
            raise ScenarioError(f"objective.{k}", table[k], "unknown key" + nearest(k, OBJECTIVE_KEYS))
    weights = table.get("weights", {"distance": 1.0})
    if not isinstance(weights, dict) or not weights:
        raise ScenarioError(
            "objective.weights", weights, "a table of metric = weight, e.g. {distance = 1, itae = 0.01}"
        )
    pairs = []
    for name, w in _flatten(weights):
        check_metric(name, f"objective.weights.{name}")
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) or w < 0:
            raise ScenarioError(f"objective.weights.{name}", w, "a finite weight >= 0")
        pairs.append((name, float(w)))
    if not any(w > 0 for _, w in pairs):
        raise ScenarioError("objective.weights", weights, "at least one weight > 0")
    mode = table.get("mode", "weighted")
    if mode not in MODES:
        raise ScenarioError("objective.mode", mode, "one of " + ", ".join(MODES))
    if mode == "pareto" and len(pairs) < 2:
        raise ScenarioError("objective.weights", weights, "at least two metrics for mode = 'pareto'")
    aggregate = table.get("aggregate", "mean")
    if aggregate not in AGGREGATES:
        raise ScenarioError("objective.aggregate", aggregate, "one of " + ", ".join(AGGREGATES))
    level = table.get("cvar_level", DEFAULT_CVAR_LEVEL)
    if isinstance(level, bool) or not isinstance(level, (int, float)) or not 0 < level <= 1:
        raise ScenarioError("objective.cvar_level", level, "a share 0 < level <= 1 of the starts")
    penalty = table.get("failure_penalty", DEFAULT_FAILURE_PENALTY)
    if isinstance(penalty, bool) or not isinstance(penalty, (int, float)) or not math.isfinite(penalty) or penalty < 0:
        raise ScenarioError("objective.failure_penalty", penalty, "a finite number >= 0")
    no_worse = table.get("no_worse", [])
    if not isinstance(no_worse, list):
        raise ScenarioError("objective.no_worse", no_worse, 'a list of metric names, e.g. ["transmissions"]')
    for name in no_worse:
        check_metric(name, "objective.no_worse")
    cases = table.get("cases", [])
    if not isinstance(cases, list) or not all(isinstance(c, dict) for c in cases):
        raise ScenarioError(
            "objective.cases",
            cases,
            'a list of override tables, e.g. [{}, {"current.speed" = 0.3}] ({} is the scenario as given)',
        )
    cases = tuple(tuple(_flatten(c)) for c in cases)
    constraints = table.get("constraints", [])
    if not isinstance(constraints, list):
        raise ScenarioError("objective.constraints", constraints, 'a list of metric names, e.g. ["itae", "distance"]')
    for name in constraints:
        check_metric(name, "objective.constraints")
    return Objective(
        tuple(pairs), mode, aggregate, float(level), float(penalty), tuple(no_worse), cases, tuple(constraints)
    )


def describe_cases(cases) -> str:
    """The cases for a report: ``as given; current.speed = 0.3, current.direction = 1.571``."""
    items = [case.items() if isinstance(case, dict) else case for case in cases]
    return "; ".join(
        ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in c) or "as given" for c in items
    )


def check_cases(objective: Objective, raw: dict, source: str) -> None:
    """Every case builds a valid scenario; else exit 2 naming the case and the key."""
    for i, case in enumerate(objective.cases):
        try:
            r = copy.deepcopy(raw)
            apply_overrides(r, list(case))
            build_scenario(r, source=source)
        except ScenarioError as err:
            raise ScenarioError(f"objective.cases[{i}].{err.field}", err.value, err.allowed) from None


# ---------------------------------------------------------------- a tune
@dataclass
class TuneConfig:
    """Everything a tune's trials depend on (stored with the study: a resume must match it)."""

    scenario: dict
    dims: list
    objective: Objective
    ranges: mc.DrawRanges
    n_starts: int
    seed: int
    sampler: str = "auto"
    batch: int = DEFAULT_BATCH
    engine: str = "compiled"
    source: str = "<tune>"
    # (metric, bound) per objective.constraints: the reference's aggregate on the tuning starts (the
    # scenario as given for a tune, the hand-set paper trigger for the trigger comparison; set_bounds)
    bounds: tuple = ()

    def __post_init__(self):
        if self.sampler not in SAMPLERS:
            raise ScenarioError("--sampler", self.sampler, "one of " + ", ".join(SAMPLERS))
        if self.sampler == "cmaes" and self.objective.mode == "pareto":
            raise ScenarioError(
                "--sampler", "cmaes", "tpe, random or auto for objective.mode = 'pareto' (CMA-ES has one objective)"
            )
        if self.batch < 1:
            raise ScenarioError("--batch", self.batch, "an integer >= 1")
        if self.objective.constraints and self.resolved_sampler() == "cmaes":
            raise ScenarioError(
                "--sampler", "cmaes", "tpe, random or auto with objective.constraints (optuna's CMA-ES takes none)"
            )
        # a tune measures the controller's gains: no plan in front of it (paper-v2's capture would hide the gains
        # on the starts it engages, cost about 0.2 s of CPU each, and fly for the proposed controller only)
        raw_controller_alone(self.scenario)
        check_cases(self.objective, self.scenario, self.source)

    def fingerprint(self) -> dict:
        from ..base.params import to_table

        out = {
            "scenario": hashlib.sha256(json.dumps(self.scenario, sort_keys=True).encode()).hexdigest()[:16],
            "space": [[d.key, d.low, d.high, d.scale] for d in self.dims],
            "objective": self.objective.table(),
            "draw": to_table(self.ranges),
            "starts": self.n_starts,
            "seed": self.seed,
            "sampler": self.resolved_sampler(),
            "batch": self.batch,
            "engine": self.engine,
        }
        if self.bounds:  # only when set, so that a study stored before constraints existed resumes
            out["bounds"] = [[m, b] for m, b in self.bounds]
        return out

    def resolved_sampler(self) -> str:
        """``auto`` is multivariate TPE: on the paper scenario's 5-key tune (benchmarks/compare_samplers.py)
        its best after 64 trials was below CMA-ES's on each of 3 seeds, and it takes a Pareto objective,
        which CMA-ES does not (docs/tune.md has the numbers)."""
        return "tpe" if self.sampler == "auto" else self.sampler


def make_sampler(config: TuneConfig, generation_seed: int):
    import optuna

    kind = config.resolved_sampler()
    if kind == "cmaes":
        if config.objective.mode == "pareto":
            raise ScenarioError(
                "--sampler", "cmaes", "tpe, random or auto for objective.mode = 'pareto' (CMA-ES has one objective)"
            )
        # popsize = batch: one generation of the sampler is one generation of trials (at least 4: CMA-ES's
        # weights need mu >= 2)
        return optuna.samplers.CmaEsSampler(
            seed=generation_seed, popsize=max(4, config.batch), warn_independent_sampling=False
        )
    if kind == "tpe":
        with warnings.catch_warnings():  # multivariate TPE: "experimental" in optuna 3.6, no warning in 5.1
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return optuna.samplers.TPESampler(
                seed=generation_seed,
                multivariate=True,
                n_startup_trials=max(10, config.batch),
                constraints_func=(
                    functools.partial(constraint_values, config)
                    if config.objective.constraints and not _sets_constraints()
                    else None
                ),
            )
    return optuna.samplers.RandomSampler(seed=generation_seed)


@functools.cache
def _sets_constraints() -> bool:
    """optuna >= 5 takes a trial's constraints from the trial (``Trial.set_constraint``, before it is
    told; its TPE reads them whenever a trial has some) and deprecates the sampler's ``constraints_func``,
    which optuna 3.6 and 4 need."""
    try:
        from optuna.trial import Trial
    except ImportError:  # no optuna: no tune runs
        return False
    return hasattr(Trial, "set_constraint")


def constraint_values(config: TuneConfig, trial) -> list:
    """optuna's constraints of a told trial: aggregate - bound per constraint (<= 0: met); a trial without
    metrics (none recorded) violates every one."""
    bounds = dict(config.bounds)
    return [_agg(trial, config.objective, m) - bounds[m] for m in config.objective.constraints]


def set_bounds(config: TuneConfig, reference: "TuneConfig | None" = None, executor=None, work=None) -> "TuneConfig":
    """``config`` with the bounds of its constraints: the aggregates of ``reference``'s scenario as given
    (default ``config``'s own) on ``config``'s tuning starts.  No constraints: ``config`` unchanged."""
    metrics = config.objective.constraints
    if not metrics:
        return config
    ref = config if reference is None else replace(reference, n_starts=config.n_starts, seed=config.seed)
    given = given_on_tuning_starts(ref, executor, work, metrics)
    return replace(config, bounds=tuple((m, given[m]) for m in metrics))


def feasible(trial, config: TuneConfig) -> bool:
    """The trial meets every constraint (none: True)."""
    return all(v <= 0.0 for v in constraint_values(config, trial)) if config.objective.constraints else True


def trial_task(config: TuneConfig, params: dict, runs, number: int) -> dict:
    """A trial as one chunk of ``montecarlo.run_chunk``: the trial's scenario over all the starts; with
    ``objective.cases``, ``{"id", "cases": [one such chunk per case]}`` (:func:`run_trial_task` runs it)."""
    raw = apply_params(config.scenario, config.dims, params)
    tasks = [
        mc.make_tasks(
            build_scenario(r, source=config.source), runs, runs.n, None, first_id=number, engine=config.engine
        )[0]
        for r in config.objective.case_scenarios(raw)
    ]
    return tasks[0] if not config.objective.cases else {"id": number, "cases": tasks}


def run_trial_task(task: dict, work=mc.run_chunk) -> dict:
    """A trial's task (:func:`trial_task`): one chunk, or one per case with their summaries joined in case order."""
    if "cases" not in task:
        return work(task)
    results = [work(t) for t in task["cases"]]
    return {"id": task["id"], "summaries": [s for r in results for s in r["summaries"]]}


def _distribution(dim: Dimension):
    import optuna

    return optuna.distributions.FloatDistribution(dim.low, dim.high, log=dim.log)


def open_storage(url: str):
    """optuna's RDB storage at ``url`` (an SQLAlchemy URL); a URL it cannot open is bad input."""
    import optuna

    try:
        storage = optuna.storages.RDBStorage(url)
    except Exception as err:  # sqlalchemy's errors (a bad URL, a missing driver) have no common base here
        raise ScenarioError(
            "--storage", url, f"an SQLAlchemy URL optuna can open ({type(err).__name__}: {err})"
        ) from None
    if storage.engine.dialect.name == "sqlite":
        _sqlite_write_ahead(storage.engine)
    return storage


def _sqlite_write_ahead(engine) -> None:
    """SQLite in write-ahead-log mode, synced at checkpoints: a commit is a write, not an fsync (17 fsyncs
    a trial took 0.3 s on a loaded disk).  A killed process loses nothing committed; only a power cut may
    lose the last commits (and a resume reruns those trials)."""
    from sqlalchemy import event

    def pragmas(connection, _record):
        cursor = connection.cursor()
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute("PRAGMA synchronous=NORMAL")
        cursor.close()

    event.listen(engine, "connect", pragmas)
    engine.dispose()  # the connections made while creating the tables: reopened with the pragmas


def open_study(config: TuneConfig, storage, name: str):
    """Create or load the study on ``storage`` (an RDBStorage); refuse one stored with another
    configuration (exit 2)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    directions = [optuna.study.StudyDirection.MINIMIZE] * config.objective.n_values
    study = optuna.create_study(storage=storage, study_name=name, directions=directions, load_if_exists=True)
    if list(study.directions) != directions:
        raise ScenarioError(
            "--study-name", name, f"a study of {len(directions)} objective(s) (that one has {len(study.directions)})"
        )
    fingerprint = config.fingerprint()
    stored = study.user_attrs.get("config")
    if stored is None:
        study.set_user_attr("config", fingerprint)
    elif stored != fingerprint:
        changed = [k for k in fingerprint if stored.get(k) != fingerprint[k]]
        raise ScenarioError(
            "--study-name",
            name,
            f"study {name!r} there was tuned with another {', '.join(changed)}: rerun it as it was, or use "
            "another --out, --storage or --study-name",
        )
    return study


@dataclass
class TuneResult:
    study: Any  # an optuna Study (optuna is imported on use)
    config: TuneConfig
    wall_time_s: float = 0.0
    trials_run: int = 0
    notes: list = field(default_factory=list)


def run_tune(
    config: TuneConfig,
    n_trials: int,
    storage,
    study_name: str = "tune",
    executor: Executor | None = None,
    progress=None,
    work=None,
) -> TuneResult:
    """Run (or resume) the tune until the study holds ``n_trials`` finished trials.

    ``executor``: any ``concurrent.futures.Executor`` (None: in this process).  ``work(task)`` runs one
    chunk (default ``montecarlo.run_chunk``; a module-level function, picklable): a trial's, or each of
    its cases' (:func:`run_trial_task`).
    ``progress(done, total)`` after every finished trial.
    """
    from optuna.trial import TrialState

    if config.objective.constraints and not config.bounds:  # the scenario as given bounds them
        config = set_bounds(config, executor=executor, work=work)
    work = functools.partial(run_trial_task, work=work or mc.run_chunk)
    storage = open_storage(storage) if isinstance(storage, str) else storage
    study = open_study(config, storage, study_name)
    runs = mc.draw_runs(
        build_scenario(config.scenario, source=config.source), config.n_starts, config.ranges, config.seed
    )
    dists = {d.key: _distribution(d) for d in config.dims}
    start = time.perf_counter()
    ran = 0

    def finished():
        return [t for t in study.get_trials(deepcopy=False) if t.state.is_finished()]

    def running():
        return [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.RUNNING]

    if progress is not None:
        progress(min(len(finished()), n_trials), n_trials)
    # a trial left running by a killed tune: run it again with its own parameters (one process writes a study)
    pending = [(t.number, dict(t.params)) for t in running()]
    while pending or len(finished()) + len(running()) < n_trials:
        if not pending:
            n_asked = len(study.trials)
            gen_seed = int(np.random.SeedSequence([config.seed, n_asked]).generate_state(1)[0])
            study.sampler = make_sampler(config, gen_seed)
            todo = min(config.batch, n_trials - len(finished()))
            for _ in range(todo):
                trial = study.ask(dists)
                pending.append((trial.number, dict(trial.params)))
        tasks = {}
        for number, params in pending:
            try:
                tasks[number] = trial_task(config, params, runs, number)
            except ScenarioError as err:  # a point the scenario refuses (keys that constrain each other)
                _refuse(study, storage, number, err)
        if executor is None:
            for number, task in tasks.items():
                ran += _tell(study, storage, config, number, work(task))
                if progress is not None:
                    progress(min(len(finished()), n_trials), n_trials)
        else:
            futures: dict[Future, int] = {executor.submit(work, task): number for number, task in tasks.items()}
            for future in as_completed(futures):
                ran += _tell(study, storage, config, futures[future], future.result())
                if progress is not None:
                    progress(min(len(finished()), n_trials), n_trials)
        pending = []
    return TuneResult(study, config, time.perf_counter() - start, ran)


def _refuse(study, storage, number: int, err: ScenarioError) -> None:
    """A trial whose point the scenario refuses: failed, with the reason (the sampler moves on)."""
    from optuna.trial import TrialState

    trial_id = storage.get_trial_id_from_study_id_trial_number(storage.get_study_id_from_name(study.study_name), number)
    storage.set_trial_user_attr(trial_id, "refused", str(err))
    study.tell(number, state=TrialState.FAIL)


def _tell(study, storage, config: TuneConfig, number: int, result: dict) -> int:
    """Record a finished trial: its metrics as user attributes, then its value(s) (one transaction each;
    a kill between them leaves it running, and a resume runs it again)."""
    values, attrs = config.objective.values(result["summaries"])
    trial_id = storage.get_trial_id_from_study_id_trial_number(storage.get_study_id_from_name(study.study_name), number)
    storage.set_trial_user_attr(trial_id, "metrics", attrs)
    if config.objective.constraints and _sets_constraints():  # before the tell, which the sampler learns from
        from optuna.trial import Trial

        trial = Trial(study, trial_id)
        frozen = storage.get_trial(trial_id)
        for metric, value in zip(config.objective.constraints, constraint_values(config, frozen), strict=True):
            if f"constraints:{metric}" not in frozen.system_attrs:  # a resumed trial may have them already
                trial.set_constraint(metric, value)
    study.tell(number, values)
    return 1


# ---------------------------------------------------------------- what is made of it
def complete_trials(study):
    from optuna.trial import TrialState

    return [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]


def best_trial(study, objective: Objective, given: dict | None = None, config: TuneConfig | None = None):
    """The tuned trial: the least value (weighted); on a Pareto front, the front's trial with the least
    weighted sum of its objectives (the weights pick one point of the front).  With ``objective.no_worse``
    and ``given`` (the scenario as given: metric -> aggregate on the tuning starts), among the trials no
    worse than it in those metrics (all trials if none is).  With ``objective.constraints`` and
    ``config`` (its bounds), among the trials that meet them; if none does, the one that misses them
    least (the sum of its relative excesses; :func:`feasible` tells which)."""
    weights = np.array([w for _, w in objective.weights])
    score = (lambda t: t.values[0]) if objective.mode == "weighted" else (lambda t: float(np.dot(weights, t.values)))
    trials = complete_trials(study)
    if objective.constraints and config is not None and trials:
        met = [t for t in trials if feasible(t, config)]
        if not met:
            bounds = dict(config.bounds)

            def excess(t):
                return sum(
                    max(0.0, v) / max(abs(bounds[m]), 1e-12)
                    for m, v in zip(objective.constraints, constraint_values(config, t), strict=True)
                )

            return min(trials, key=excess)
        trials = met
    if objective.no_worse and given is not None:
        within = [t for t in trials if all(_agg(t, objective, m) <= given[m] for m in objective.no_worse)]
        trials = within or trials
    elif objective.mode == "pareto" and not objective.constraints:
        trials = study.best_trials
    return min(trials, key=score)


def _agg(trial, objective: Objective, name: str) -> float:
    """A trial's aggregate of one metric over the tuning starts (recomputed from the per-metric means
    when the metric is not one of the objective's)."""
    metrics = trial.user_attrs.get("metrics", {})
    if name in metrics.get("aggregate", {}):
        return float(metrics["aggregate"][name])
    value = metrics.get("mean", {}).get(name)
    return math.inf if value is None else float(value)


def given_on_tuning_starts(config: "TuneConfig", executor=None, work=None, metrics=None) -> dict:
    """The scenario as given on the tuning starts: its aggregate of every metric ``no_worse`` names (or
    of ``metrics``)."""
    objective = config.objective
    names = tuple(objective.no_worse if metrics is None else metrics)
    runs = mc.draw_runs(
        build_scenario(config.scenario, source=config.source), config.n_starts, config.ranges, config.seed
    )
    check = evaluate(config, config.scenario, runs, executor, work)
    per_run = objective.per_run(check["summaries"], names)
    return {m: objective.reduce(per_run[:, j]) for j, m in enumerate(names)}


def pareto_mask(points: np.ndarray) -> np.ndarray:
    """Points (n, 2) not dominated by any other (both minimised)."""
    keep = np.ones(points.shape[0], bool)
    for i in range(points.shape[0]):
        dominated = np.all(points <= points[i], axis=1) & np.any(points < points[i], axis=1)
        keep[i] = not dominated.any()
    return keep


def figure_axes(objective: Objective) -> tuple:
    """The two metrics the Pareto figure draws: the objective's first two, else its one and transmissions."""
    names = list(objective.metrics)
    if len(names) >= 2:
        return names[0], names[1]
    other = "transmissions" if names[0] != "transmissions" else "distance"
    return names[0], other


def _axis_value(trial, name):
    metrics = trial.user_attrs.get("metrics", {})
    if name in metrics.get("aggregate", {}):
        return metrics["aggregate"][name]
    return metrics.get("mean", {}).get(name.partition(".")[0])


def pareto_figure(path, study, objective: Objective, best) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ax_names = figure_axes(objective)
    trials = complete_trials(study)
    pts = [(_axis_value(t, ax_names[0]), _axis_value(t, ax_names[1]), t) for t in trials]
    pts = [p for p in pts if p[0] is not None and p[1] is not None]
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    if pts:
        xy = np.array([(p[0], p[1]) for p in pts], float)
        mask = pareto_mask(xy)
        ax.scatter(xy[~mask, 0], xy[~mask, 1], s=12, c="0.7", label="trials")
        order = np.argsort(xy[mask, 0])
        ax.plot(xy[mask, 0][order], xy[mask, 1][order], "o-", c="C0", ms=4, label="Pareto front")
        b = [p for p in pts if p[2].number == best.number]
        if b:
            ax.scatter([b[0][0]], [b[0][1]], s=80, marker="*", c="C3", zorder=5, label=f"tuned (trial {best.number})")
    ax.set_xlabel(ax_names[0])
    ax.set_ylabel(ax_names[1])
    ax.set_title(f"{len(trials)} trials: {ax_names[0]} against {ax_names[1]} ({objective.aggregate} over the starts)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def importances(study, objective: Objective) -> dict | str:
    """Parameter importances (optuna's PED-ANOVA: no extra package, fine on a few dozen trials); a note if
    there are too few trials or parameters."""
    import optuna

    if len(complete_trials(study)) < 4:
        return "too few trials (< 4)"
    if len(study.trials[0].params) < 2:
        return "one parameter: nothing to compare"
    target = (
        None if objective.mode == "weighted" else (lambda t: float(np.dot([w for _, w in objective.weights], t.values)))
    )
    try:
        evaluator = optuna.importance.PedAnovaImportanceEvaluator()
        with warnings.catch_warnings():  # its reminder that it ranks for low values: ours are minimised
            warnings.simplefilter("ignore", UserWarning)
            return {
                k: float(v)
                for k, v in optuna.importance.get_param_importances(study, evaluator=evaluator, target=target).items()
            }
    except (ValueError, RuntimeError) as err:
        return f"not computed: {err}"


def evaluate(config: TuneConfig, raw: dict, runs, executor=None, work=None, chunk: int = 50) -> dict:
    """The objective and the metrics of scenario ``raw`` on ``runs`` (the held-out check, the round trip)."""
    work = work or mc.run_chunk
    tasks = [
        t
        for r in config.objective.case_scenarios(raw)
        for t in mc.make_tasks(build_scenario(r, source=config.source), runs, chunk, None, engine=config.engine)
    ]
    if executor is None:
        results = [work(t) for t in tasks]
    else:
        results = [f.result() for f in [executor.submit(work, t) for t in tasks]]
    summaries = [s for r in results for s in r["summaries"]]
    values, attrs = config.objective.values(summaries)
    return {"values": values, **attrs, "runs": len(summaries), "summaries": summaries}


def holdout_runs(config: TuneConfig, n: int):
    """Starts n_starts ... n_starts + n - 1 of the tune's draws: never seen by the tuning."""
    scenario = build_scenario(config.scenario, source=config.source)
    return mc.draw_runs(scenario, n, config.ranges, config.seed, start=config.n_starts)


def constraint_report(study, config: TuneConfig, best) -> dict | None:
    """The constraints' bounds, how many complete trials met them, and whether the tuned one does."""
    if not config.objective.constraints:
        return None
    trials = complete_trials(study)
    return {
        "bounds": dict(config.bounds),
        "feasible_trials": sum(feasible(t, config) for t in trials),
        "tuned_feasible": feasible(best, config),
    }


def _trial_row(trial) -> dict:
    return {
        "number": trial.number,
        "values": list(trial.values),
        "params": dict(trial.params),
        **{k: trial.user_attrs.get("metrics", {}).get(k) for k in ("stops", "mean", "aggregate")},
    }


def _public(check: dict) -> dict:
    return {k: v for k, v in check.items() if k != "summaries"}


def report(result: TuneResult, n_holdout: int, executor=None, work=None, top: int = 10) -> dict:
    """The tune as data: the best trials, importances, and the held-out check (the scenario as given
    against the tuned one on ``n_holdout`` starts the tuning never saw)."""
    study, config = result.study, result.config
    objective = config.objective
    given = given_on_tuning_starts(config, executor, work) if objective.no_worse else None
    best = best_trial(study, objective, given, config)
    trials = complete_trials(study)
    if objective.mode == "weighted":
        ranked = sorted(trials, key=lambda t: t.values[0])[:top]
    else:
        ranked = sorted(study.best_trials, key=lambda t: float(np.dot([w for _, w in objective.weights], t.values)))
    out = {
        "study": {
            "name": study.study_name,
            "trials_complete": len(trials),
            "trials_run_now": result.trials_run,
            "wall_time_s": result.wall_time_s,
            **config.fingerprint(),
        },
        "objective": objective.table(),
        "space": [{"key": d.key, "low": d.low, "high": d.high, "scale": d.scale} for d in config.dims],
        "best": _trial_row(best),
        "no_worse": list(objective.no_worse),
        "given_on_tuning_starts": given,
        "constraints": constraint_report(study, config, best),
        "top": [_trial_row(t) for t in ranked],
        "importances": importances(study, objective),
        "pareto_axes": list(figure_axes(objective)),
        "holdout": None,
    }
    if n_holdout > 0:
        runs = holdout_runs(config, n_holdout)
        given = evaluate(config, config.scenario, runs, executor, work)
        tuned = evaluate(config, apply_params(config.scenario, config.dims, best.params), runs, executor, work)
        out["holdout"] = {
            "starts": n_holdout,
            "first_index": config.n_starts,
            "given": _public(given),
            "tuned": _public(tuned),
        }
    return out


def tuned_toml(result: TuneResult, rep: dict, command: str | None) -> str:
    """The tuned scenario, every key resolved, with where it came from in its header."""
    from ..schema.scenario import dump_toml

    config = result.config
    best = result.study.trials[rep["best"]["number"]]
    raw = apply_params(config.scenario, config.dims, best.params)
    lines = [
        f"# Tuned by auv-track tune from {config.source}: trial {best.number} of {rep['study']['trials_complete']},",
        f"# objective {config.objective.mode} {config.objective.aggregate} = {', '.join(f'{v:.6g}' for v in best.values)}"
        f" on {config.n_starts} starts (draw seed {config.seed})"
        + (
            f", each in {len(config.objective.cases)} cases ({describe_cases(config.objective.cases)})."
            if config.objective.cases
            else "."
        ),
    ]
    if command:
        lines.append(f"# Command: {command}")
    lines.append("# Tuned keys: " + ", ".join(f"{k} = {v:.6g}" for k, v in best.params.items()))
    return "\n".join(lines) + "\n\n" + dump_toml(raw)


def _fmt(x, spec=".4g"):
    if x is None:
        return "–"
    if isinstance(x, float):
        return format(x, spec)
    return str(x)


def constraint_line(con: dict) -> str:
    bounds = ", ".join(f"{m} <= {b:.5g}" for m, b in con["bounds"].items())
    verdict = "meets them" if con["tuned_feasible"] else "misses them too: it is the trial nearest to them"
    return (
        f"- constraints (on the tuning starts, the sampler's and the tuned trial's): {bounds}; "
        f"{con['feasible_trials']} trials meet them, the tuned one {verdict}"
    )


def markdown(rep: dict) -> str:
    st = rep["study"]
    obj = rep["objective"]
    weights = " + ".join(f"{w:g} {m}" for m, w in obj["weights"].items())
    what = weights if obj["mode"] == "weighted" else "Pareto of " + ", ".join(obj["weights"])
    agg = obj["aggregate"] + (f" (worst {obj['cvar_level']:.0%})" if obj["aggregate"] == "cvar" else "")
    lines = [
        f"# Tune: {st['trials_complete']} trials ({st['trials_run_now']} run now, {st['wall_time_s']:.1f} s)",
        "",
        f"- objective: {what}, {agg} over {st['starts']} starts (draw seed {st['seed']}); "
        f"a stopped run scores {obj['failure_penalty']:g} in every metric",
        f"- sampler: {st['sampler']}, {st['batch']} trials per generation",
        *([f"- cases: every start once in each of {describe_cases(obj['cases'])}"] if obj.get("cases") else []),
        *(
            [
                f"- tuned trial: the best of those no worse than the scenario as given in {', '.join(rep['no_worse'])} "
                f"(given, on the tuning starts: "
                + ", ".join(f"{k} = {v:.5g}" for k, v in (rep.get("given_on_tuning_starts") or {}).items())
                + ")"
            ]
            if rep.get("no_worse")
            else []
        ),
        *([constraint_line(rep["constraints"])] if rep.get("constraints") else []),
        "- space: " + ", ".join(f"{d['key']} in [{d['low']:g}, {d['high']:g}] ({d['scale']})" for d in rep["space"]),
        "",
        "## Best trials" if obj["mode"] == "weighted" else "## The Pareto front",
        "",
    ]
    keys = [d["key"] for d in rep["space"]]
    head = ["trial", "value(s)", "stops", *ALL_METRICS, *keys]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for row in rep["top"]:
        mean = row["mean"] or {}
        cells = [str(row["number"]), ", ".join(f"{v:.5g}" for v in row["values"]), _fmt(row["stops"])]
        cells += [_fmt(mean.get(m)) for m in ALL_METRICS] + [_fmt(row["params"][k], ".5g") for k in keys]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Metrics are means over the completed runs of the tuning starts.", "", "## Parameter importances", ""]
    imp = rep["importances"]
    if isinstance(imp, dict):
        lines += [f"- {k}: {v:.3f}" for k, v in imp.items()]
    else:
        lines.append(f"- {imp}")
    ho = rep["holdout"]
    lines += ["", "## Held-out check", ""]
    if ho is None:
        lines.append("- none (--holdout 0)")
    else:
        lines.append(f"{ho['starts']} starts (draw indices {ho['first_index']} on), never seen by the tuning.")
        lines.append("")
        lines.append("| scenario | value(s) | stops | " + " | ".join(ALL_METRICS) + " |")
        lines.append("|---|---|---|" + "---|" * len(ALL_METRICS))
        for name in ("given", "tuned"):
            c = ho[name]
            cells = [name, ", ".join(f"{v:.5g}" for v in c["values"]), str(c["stops"])]
            cells += [_fmt(c["mean"].get(m)) for m in ALL_METRICS]
            lines.append("| " + " | ".join(cells) + " |")
    lines += ["", f"Figure: pareto.png ({rep['pareto_axes'][0]} against {rep['pareto_axes'][1]}, every trial)."]
    return "\n".join(lines) + "\n"
