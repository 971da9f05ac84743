"""N independent closed-loop runs: the compiled loop of ``auv_mujoco.engine.kernel`` over runs.

A batch is :func:`auv_mujoco.engine.kernel.run_chunk` over its runs, window by
window of :data:`WINDOW` samples: the kernel writes each sample's log row
into a buffer (runs x WINDOW x columns), and recorders decide what is kept:

* the reductions that the per-run summaries need (always; full rate);
* a decimated log, every ``log_every``-th row (``log_every = 1``: the full
  log, as a single run keeps it; ``None``: none).

A single run on the analytic 5-DOF plant is the same kernel with one run, so
a batch member equals the single run with the same initial state, seed and
disturbance phase bit for bit, on any CPU (``tests/test_batch.py``), a
compiled plugin's too (``tests/test_compiled_plugins.py``).  Where the
compiled loop steps one run at a time (MuJoCo: one mjData; REMUS 100: its
15-state run) or a component has no compiled kernel (the Python loop), the
batch runs member by member, each member being its single run, with the
same recorders.

What may differ between the runs of one batch (a :class:`RunSet`): the
initial state, the uncertainty seed and the disturbance phase.  Everything
else (gains, T_c, limits, the disturbance scale...) is shared: a sweep over
scenario keys runs one batch per grid point (``auv_mujoco.studies.sweep``).

Failures keep the single run's semantics per run: a run whose controller
fails at sample k stops at time k dt with samples 0..k-1 logged; a run
whose plant state becomes non-finite or reaches |theta| = pi/2 stops at
(k+1) dt with sample k logged.  The kernel stops computing a failed run.

Memory: the window buffer (runs x 256 x 76 floats: 78 MB for 500 runs),
the trigger flags at full rate (1 byte per run, channel and sample, for the
median inter-event time) and the decimated log (``benchmarks/bench_batch.py``
prints the peak).

The per-run summaries are those of :func:`auv_mujoco.engine.metrics.summarize`,
computed from the reductions; ``tests/test_batch.py`` checks them against
``summarize`` of the single runs.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numpy as np

from ..base.errors import ScenarioError
from ..components.uncertainty import UncertaintyStream
from ..core.jit import compiled
from .driver import AnalyticStage, OffPathAfter, drive
from .metrics import build_summary, literal_transform, path_turns, scenario_tc
from .metrics import json_float as _f
from .results import Results, column_layout
from .simulation import (
    capture_hull,
    capture_mode,
    check_engine,
    compiled_loop,
    loop_components,
    loop_for,
    plant_class,
    simulate,
    simulate_predicted,
)

WINDOW = 256
"""Samples per kernel call and reduction window."""


@dataclass(frozen=True)
class RunSet:
    """What differs between the runs of one batch, one row per run.

    ``eta0`` (N, 5) and ``nu0`` (N, 5) initial states, ``seed`` (N,) the
    uncertainty seeds, ``phase`` (N,) the disturbance phases (s), ``index``
    (N,) the runs' ids in their study (for tables; no effect on a run).
    """

    eta0: np.ndarray
    nu0: np.ndarray
    seed: np.ndarray
    phase: np.ndarray
    index: np.ndarray

    @property
    def n(self) -> int:
        return int(self.seed.shape[0])

    @classmethod
    def nominal(cls, scenario, n: int = 1, start: int = 0) -> "RunSet":
        """n copies of the scenario's own initial state, seed and phase."""
        return cls(
            np.tile(np.array(scenario.initial.eta, float), (n, 1)),
            np.tile(np.array(scenario.initial.nu, float), (n, 1)),
            np.full(n, scenario.simulation.seed, dtype=np.int64),
            np.full(n, float(scenario.disturbance.phase)),
            np.arange(start, start + n),
        )

    def take(self, sl) -> "RunSet":
        return RunSet(self.eta0[sl], self.nu0[sl], self.seed[sl], self.phase[sl], self.index[sl])

    def overrides(self, i: int) -> list:
        """The ``--set`` overrides that make run i a single-run scenario."""
        return [
            ("initial.eta", [float(x) for x in self.eta0[i]]),
            ("initial.nu", [float(x) for x in self.nu0[i]]),
            ("simulation.seed", int(self.seed[i])),
            ("disturbance.phase", float(self.phase[i])),
        ]

    def member_scenario(self, scenario, i: int):
        """The scenario that ``simulate`` runs to reproduce batch member i."""
        return scenario.with_overrides(self.overrides(i))


@compiled
def reduce_window(rows, k0, done, dt, k_tc, band, distance_band, literal, columns, acc, counts, fired):
    """One pass over a window of log rows (runs, K, width): the full-rate
    reductions that ``metrics.summarize`` computes from a whole log.

    ``columns``: the first column of delta, bound (-1: none), applied,
    triggered, saturated, nu, eta and reference.  Per run r, ``acc[r]``
    holds the float accumulators (rows ``ACC_*``, 3 channels each) and
    ``counts[r]`` the integer ones (rows ``COUNT_*``); ``fired[r, k]`` the
    transmissions.  Samples k >= done[r] (not logged: the run failed) are
    skipped, as summarize never sees them.
    """
    delta_c, bound_c, applied_c, triggered_c, saturated_c, nu_c, eta_c, ref_c = columns
    for r in range(rows.shape[0]):
        for j in range(rows.shape[1]):
            k = k0 + j
            row = rows[r, j]
            if k == 0:  # metrics.bound_violations (literal): the far side of varpi from where delta(0) started
                for i in range(3):
                    bound0 = row[bound_c + i] if bound_c >= 0 else np.inf
                    acc[r, ACC_SIDE, i] = 1.0 if bound0 - row[delta_c + i] >= 0 else -1.0
            if k >= done[r]:
                continue
            t = k * dt
            after = k >= k_tc
            for i in range(3):
                d = abs(row[delta_c + i])
                fired[r, k, i] = row[triggered_c + i] > 0.5
                acc[r, ACC_SUM_ABS, i] += d
                acc[r, ACC_SUM_TABS, i] += d * t
                if after:
                    acc[r, ACC_MAX_AFTER, i] = max(acc[r, ACC_MAX_AFTER, i], d)
                if d > band[i]:
                    counts[r, COUNT_LAST_OUTSIDE, i] = k
                bound = row[bound_c + i] if bound_c >= 0 else np.inf
                if literal:
                    violated = (bound - row[delta_c + i]) * acc[r, ACC_SIDE, i] <= 0
                else:
                    violated = d >= bound
                if violated:
                    counts[r, COUNT_VIOLATIONS, i] += 1
                applied = row[applied_c + i]
                acc[r, ACC_ENERGY, i] += applied * applied
                if k > 0:
                    acc[r, ACC_TV, i] += abs(applied - acc[r, ACC_PREVIOUS, i])
                acc[r, ACC_PREVIOUS, i] = applied
                if row[saturated_c + i] > 0.5:
                    counts[r, COUNT_SATURATED, i] += 1
            dx = row[eta_c] - row[ref_c]
            dy = row[eta_c + 1] - row[ref_c + 1]
            dz = row[eta_c + 2] - row[ref_c + 2]
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            acc[r, ACC_DISTANCE, 0] += dist
            if after:
                acc[r, ACC_DISTANCE, 1] += dist
                acc[r, ACC_DISTANCE, 2] = max(acc[r, ACC_DISTANCE, 2], dist)
                if row[nu_c] < 0:
                    counts[r, COUNT_SCALARS, 0] += 1  # reversing after T_c
            if dist > distance_band:
                counts[r, COUNT_SCALARS, 1] = k  # the last sample outside the distance band
            acc[r, ACC_PSI_LAST, 0] = row[eta_c + 4]  # the last logged sample's yaw is the run's last


ACC_SUM_ABS, ACC_SUM_TABS, ACC_MAX_AFTER, ACC_ENERGY, ACC_TV, ACC_PREVIOUS = 0, 1, 2, 3, 4, 5
ACC_SIDE, ACC_DISTANCE, ACC_PSI_LAST = 6, 7, 8  # ACC_DISTANCE: sum, sum after T_c, max after T_c
COUNT_LAST_OUTSIDE, COUNT_VIOLATIONS, COUNT_SATURATED, COUNT_SCALARS = 0, 1, 2, 3


class _Reductions:
    """The full-rate reductions that ``summarize`` reads, accumulated window by
    window by :func:`reduce_window` (a recorder of reductions only: the rows
    of a window are reduced while they are in cache)."""

    def __init__(self, n_runs, n_samples, dt, Tc, band, eta0, literal, layout, distance_band=0.1):
        N = n_runs
        self.N, self.dt, self.n_samples = N, dt, n_samples
        # summarize's "after T_c": t >= T_c - 1e-12 with t = k dt
        k_tc = 0
        while k_tc < n_samples and not k_tc * dt >= Tc - 1e-12:
            k_tc += 1
        self.k_tc = k_tc
        self.band = np.asarray(band, float)
        self.literal = bool(literal)
        self.distance_band = float(distance_band)
        names = layout.names

        def first(name):
            sl = layout.slice(name)
            return sl.start if isinstance(sl, slice) else sl

        self.columns = (
            first("delta" if "delta" in names else "los"),
            first("bound") if "bound" in names else -1,
            first("applied"),
            first("triggered"),
            first("saturated"),
            first("nu"),
            first("eta"),
            first("reference"),
        )
        self.fired = np.zeros((N, n_samples, 3), dtype=np.bool_)
        self.acc = np.zeros((N, 9, 3))
        self.acc[:, ACC_MAX_AFTER] = -np.inf
        self.acc[:, ACC_DISTANCE, 2] = -np.inf
        self.acc[:, ACC_PSI_LAST, 0] = np.asarray(eta0, float)[:, 4]
        self.counts = np.zeros((N, 4, 3), dtype=np.int64)
        self.counts[:, COUNT_LAST_OUTSIDE] = -1
        self.counts[:, COUNT_SCALARS, 1] = -1
        self.psi_first = np.array(eta0[:, 4], float)

    def add(self, k0, rows, done):
        """Reduce samples k0 ... k0 + K - 1 from ``rows`` (runs, K, columns);
        ``done`` (runs,): samples logged per run."""
        reduce_window(
            rows,
            k0,
            np.ascontiguousarray(done, dtype=np.int64),
            self.dt,
            self.k_tc,
            self.band,
            self.distance_band,
            self.literal,
            self.columns,
            self.acc,
            self.counts,
            self.fired,
        )

    # the accumulators by the names _summaries reads
    sum_abs = property(lambda self: self.acc[:, ACC_SUM_ABS])
    sum_tabs = property(lambda self: self.acc[:, ACC_SUM_TABS])
    max_after = property(lambda self: self.acc[:, ACC_MAX_AFTER])
    energy = property(lambda self: self.acc[:, ACC_ENERGY])
    tv = property(lambda self: self.acc[:, ACC_TV])
    last_outside = property(lambda self: self.counts[:, COUNT_LAST_OUTSIDE])
    violations = property(lambda self: self.counts[:, COUNT_VIOLATIONS])
    sat_count = property(lambda self: self.counts[:, COUNT_SATURATED])
    reverse_after = property(lambda self: self.counts[:, COUNT_SCALARS, 0])
    dist_last_outside = property(lambda self: self.counts[:, COUNT_SCALARS, 1])
    dist_sum = property(lambda self: self.acc[:, ACC_DISTANCE, 0])
    dist_sum_after = property(lambda self: self.acc[:, ACC_DISTANCE, 1])
    dist_max_after = property(lambda self: self.acc[:, ACC_DISTANCE, 2])
    psi_last = property(lambda self: self.acc[:, ACC_PSI_LAST, 0])


class _ReferenceLog:
    """The minimum of a Results that ``metrics.path_turns`` reads."""

    def __init__(self, ref):
        self.ref = ref

    def __getitem__(self, name):
        return self.ref


def _summaries(red: _Reductions, done, failures, scenario_dict, reference, wall_share, plant_name):
    """Per-run dicts with exactly the keys and meaning of ``metrics.summarize``."""
    dt = red.dt
    n_total = red.n_samples
    times = np.arange(n_total) * dt
    ref_all = reference.positions(times)
    turns_cache = {}
    Tc = float(scenario_dict.get("controller", {}).get("Tc", 5.0))
    band = scenario_dict.get("metrics", {}).get("settle_band", [0.1, 0.05, 0.05])
    out = []
    for r in range(red.N):
        n = int(done[r])
        n_after = max(0, n - red.k_tc)
        if n not in turns_cache:
            turns_cache[n] = path_turns(_ReferenceLog(ref_all[:n]))
        fired = red.fired[r, :n]
        triggers = fired.sum(axis=0)
        iets = [np.diff(times[:n][fired[:, i]]) for i in range(3)]

        if n:
            mean_abs = red.sum_abs[r] / n
            iae = red.sum_abs[r] * dt
            itae = red.sum_tabs[r] * dt
            energy = red.energy[r] * dt
            tv = red.tv[r]
            settle = []
            for i in range(3):
                last = int(red.last_outside[r, i])
                settle.append(0.0 if last < 0 else (None if last == n - 1 else float(times[last])))
            last = int(red.dist_last_outside[r])
            dist_settle = 0.0 if last < 0 else (None if last == n - 1 else float(times[last]))
        else:
            mean_abs = iae = itae = energy = tv = settle = [None] * 3
            dist_settle = None
        max_after = red.max_after[r] if n_after else [None] * 3
        violations = red.violations[r] if n else np.zeros(3, int)
        summary = build_summary(
            failure=failures[r],
            n=n,
            duration=_f((n - 1) * dt) if n else 0.0,
            Tc=Tc,
            band=band,
            mean_abs=mean_abs,
            max_after=max_after,
            settle=settle,
            violations=violations,
            triggers=triggers,
            saturated_fraction=red.sat_count[r] / n if n else [None] * 3,
            reverse_after=_f(red.reverse_after[r] / n_after) if n_after else None,
            net_yaw=_f((red.psi_last[r] - red.psi_first[r]) / (2 * np.pi)) if n else 0.0,
            reference_turns=turns_cache[n],
            distance=(
                _f(red.dist_sum[r] / n) if n else None,
                _f(red.dist_sum_after[r] / n_after) if n_after else None,
                _f(red.dist_max_after[r]) if n_after else None,
                dist_settle,
            ),
            iae=iae,
            itae=itae,
            energy=energy,
            tv=tv,
            inter_events=iets,
            wall_time_s=wall_share,
            plant=plant_name,
        )
        out.append(summary)
    return out


class DecimatedResults(Results):
    """One batch member's log, every ``extra['log_every']``-th sample.

    Plots read it like any :class:`Results`; its :meth:`summary` is the one
    computed at full rate during the batch (a summary of the decimated log
    would be a different, coarser number)."""

    def summary(self) -> dict:
        return self.extra["summary"]


@dataclass
class BatchResults:
    """What a batch returns: per-run summaries, failures and decimated logs."""

    runs: RunSet
    summaries: list
    failures: list
    done: np.ndarray
    log: np.ndarray | None  # (n_logged, width, N) or None
    log_samples: np.ndarray | None  # sample index of each logged row
    layout: object
    scenario: dict
    log_every: int | None
    wall_time_s: float
    engine: str = "compiled"
    plant: str = "AnalyticPlant"

    @property
    def n(self) -> int:
        return self.runs.n

    def member(self, i: int) -> DecimatedResults:
        """Run i as a :class:`Results` (its decimated log, its full-rate summary)."""
        if self.log is None:
            raise ValueError("this batch kept no log (log_every = None)")
        rows = self.log_samples < self.done[i]
        scen = dict(self.scenario)
        scen["initial"] = {"eta": [float(x) for x in self.runs.eta0[i]], "nu": [float(x) for x in self.runs.nu0[i]]}
        scen["simulation"] = {**scen["simulation"], "seed": int(self.runs.seed[i])}
        scen["disturbance"] = {**scen["disturbance"], "phase": float(self.runs.phase[i])}
        return DecimatedResults(
            log=np.ascontiguousarray(self.log[rows, :, i]),
            layout=self.layout,
            scenario=scen,
            failure=self.failures[i],
            wall_time_s=self.wall_time_s / self.n,
            plant=self.plant,
            extra={"log_every": self.log_every, "summary": self.summaries[i], "engine": self.engine},
        )


class BatchRecorder:
    """The recorder of a batch (``driver.drive``): the full-rate reductions that the summaries need, and the
    log every ``log_every``-th sample (None: none), from a window buffer of runs x WINDOW x columns."""

    def __init__(self, scenario, runs: RunSet, layout, log_every: int | None):
        sim = scenario.simulation
        n = sim.n_steps
        scenario_dict = scenario.to_dict()
        self.reductions = _Reductions(
            runs.n,
            n + 1,
            sim.dt,
            scenario_tc(scenario_dict),
            scenario.metrics.settle_band,
            runs.eta0,
            literal_transform(scenario_dict),
            layout,
            scenario.metrics.distance_band,
        )
        if log_every is not None:
            self.log_samples = np.arange(0, n + 1, int(log_every))
            self.log = np.zeros((self.log_samples.size, layout.width, runs.n))
        else:
            self.log_samples = self.log = None
        self.rows = np.zeros((runs.n, WINDOW, layout.width))

    def buffer(self, k0, k1):
        return self.rows

    def add(self, k0, window, done):
        self.reductions.add(k0, window, done)
        if self.log is not None:
            samples = self.log_samples
            j = np.nonzero((samples >= k0) & (samples < k0 + window.shape[1]))[0]
            self.log[j] = np.transpose(window[:, samples[j] - k0], (1, 2, 0))


def _check(scenario, log_every):
    if log_every is not None and (isinstance(log_every, bool) or int(log_every) < 1):
        raise ScenarioError("log_every", log_every, "a whole number of samples >= 1, or None for no log")


def simulate_batch(
    scenario,
    runs: RunSet | None = None,
    log_every: int | None = 100,
    progress=None,
    engine: str = "compiled",
    stop_off_path_after: float | None = None,
) -> BatchResults:
    """Run the batch ``runs`` (default: one nominal run) of ``scenario``.

    ``log_every``: keep the full log row every this many samples (1: every
    sample, as ``simulate`` does; None: no log, summaries only).  ``engine``
    as for :func:`~auv_mujoco.engine.simulation.simulate`.  Never raises
    :class:`~auv_mujoco.base.errors.SimulationFailure`: each run's failure is in
    ``failures[i]`` (the dict of ``Results.failure``).  ``stop_off_path_after``
    as for ``simulate`` (the N-runs-per-call loop; a member stops at the end
    of its window, :data:`WINDOW`).
    """
    _check(scenario, log_every)
    runs = runs if runs is not None else RunSet.nominal(scenario, 1)
    check_engine(engine)
    if capture_mode(scenario) == "planned" and engine == "compiled":
        return _captured_batch(scenario, runs, log_every, progress)
    controller, trigger = loop_components(scenario)
    chosen = compiled_loop(scenario, plant_class(scenario), controller, trigger) if engine == "compiled" else None
    # N runs in one call on the analytic 5-DOF plant; MuJoCo (one mjData) and REMUS 100 (one 15-state run)
    # step one run at a time, each the single run's loop; without kernels, the Python loop
    if chosen is None or chosen.loop != "analytic-5dof":
        return _batch_members(scenario, runs, log_every, progress, "python" if chosen is None else "compiled")
    controller_spec, trigger_spec = chosen.controller, chosen.trigger
    module = loop_for(controller, chosen, scenario)

    N = runs.n
    sim = scenario.simulation
    dt, n = sim.dt, sim.n_steps
    lk = module.loop_kernel(scenario, controller_spec, trigger_spec, plant=chosen.plant.params)
    layout = column_layout(controller.DIAGNOSTICS)
    scenario_dict = scenario.to_dict()
    recorder = BatchRecorder(scenario, runs, layout, log_every)
    phases = runs.phase.astype(float)
    state = AnalyticStage(module, lk, controller_spec, trigger_spec, runs.eta0, runs.nu0, phases, chosen.plant)
    uncertainty = UncertaintyStream(scenario.uncertainty.mode, scenario.uncertainty.delta, [int(s) for s in runs.seed])
    stop = OffPathAfter.at(stop_off_path_after, scenario, layout)
    wall = drive(state, uncertainty, n + 1, recorder, WINDOW, progress, stop=stop)
    done = state.done(n + 1)
    red, log, log_samples = recorder.reductions, recorder.log, recorder.log_samples
    failures = [state.failure(r, dt) for r in range(N)]
    summaries = _summaries(red, done, failures, scenario_dict, scenario.reference, wall / N, "AnalyticPlant")
    return BatchResults(
        runs=runs,
        summaries=summaries,
        failures=failures,
        done=done,
        log=log,
        log_samples=log_samples,
        layout=layout,
        scenario=scenario_dict,
        log_every=None if log_every is None else int(log_every),
        wall_time_s=wall,
    )


def _captured_batch(scenario, runs, log_every, progress):
    """A batch with the planned capture: each member the capture engages (engage = "late": the controller alone,
    flown as one compiled batch on the model hull, is not on p_h by the latest arrival; "always": every member)
    run by ``simulate``, one by one, and the others as one batch without the capture on the compiled loop (N
    runs per call).  So a member equals its single run, and a start the controller settles in time costs a
    compiled batch member, not a single run of its own; an engaged member is not flown in that batch too (its
    result would be replaced: at T_c = 2 s that was 97 % of the pt-study's batch).  Every member's summary
    carries its capture record."""
    from .capture import (
        capture_record,
        in_time_or_late,
        latest_arrival,
        predicted_settling,
        prediction_overrides,
        unplanned_by,
    )

    off = scenario.with_overrides([("capture.mode", "off")])
    controller, trigger = loop_components(off)
    chosen = compiled_loop(off, plant_class(off), controller, trigger)
    if chosen is None or chosen.loop != "analytic-5dof":
        return _batch_members(scenario, runs, log_every, progress, "compiled")
    p = scenario.capture
    latest = latest_arrival(scenario)
    alone = [math.inf] * runs.n
    if p.engage == "late":
        hull = capture_hull(scenario, plant_class(scenario))
        model = scenario.with_overrides(prediction_overrides(scenario, p, hull))
        predicted = simulate_batch(model, runs, log_every=None, stop_off_path_after=latest)
        alone = [
            in_time_or_late(
                predicted_settling(s["completed"], s["failure"], s["distance_to_reference"]["settling_time"]), latest
            )
            for s in predicted.summaries
        ]
    in_time = np.array([a <= latest for a in alone], dtype=bool)
    batch = _members_batch(off, runs, in_time, log_every, progress)
    batch.scenario = scenario.to_dict()
    for i in range(runs.n):
        if in_time[i]:  # the controller alone in time: the member as it is, bit for bit
            batch.summaries[i]["capture"] = capture_record(p.engage, alone[i], planned_by=unplanned_by(p))
            continue
        member = simulate_predicted(runs.member_scenario(scenario, i), alone[i] if p.engage == "late" else None)
        batch.summaries[i] = member.summary()
        batch.failures[i] = member.failure
        batch.done[i] = member.samples
        if batch.log is not None:
            rows = member.log[:: int(log_every)]
            batch.log[:, :, i] = 0.0
            batch.log[: rows.shape[0], :, i] = rows
    return batch


def _members_batch(scenario, runs: RunSet, keep: np.ndarray, log_every, progress) -> BatchResults:
    """:func:`simulate_batch` of the members ``keep`` (a mask over ``runs``) as one compiled batch, returned
    as a batch of all ``runs.n`` members whose others are empty places (summary None, no samples) for the
    caller to fill: a batch member does not depend on the batch it is in (the module docstring)."""
    index = np.flatnonzero(keep)
    if index.size == runs.n:
        return simulate_batch(scenario, runs, log_every, progress)
    if index.size:
        part = simulate_batch(scenario, runs.take(index), log_every, progress)
        layout, wall, scenario_dict = part.layout, part.wall_time_s, part.scenario
    else:
        part, layout, wall, scenario_dict = (
            None,
            column_layout(loop_components(scenario)[0].DIAGNOSTICS),
            0.0,
            scenario.to_dict(),
        )
    summaries: list = [None] * runs.n
    failures: list = [None] * runs.n
    done = np.zeros(runs.n, dtype=np.int64)
    log = log_samples = None
    if log_every is not None:
        log_samples = np.arange(0, scenario.simulation.n_steps + 1, int(log_every))
        log = np.zeros((log_samples.size, layout.width, runs.n))
    if part is not None:
        for j, i in enumerate(index):
            summaries[i], failures[i] = part.summaries[j], part.failures[j]
        done[index] = part.done
        if log is not None:
            log[:, :, index] = part.log
    return BatchResults(runs=runs, summaries=summaries, failures=failures, done=done, log=log,
                        log_samples=log_samples, layout=layout, scenario=scenario_dict,
                        log_every=None if log_every is None else int(log_every), wall_time_s=wall)  # fmt: skip


def _batch_members(scenario, runs, log_every, progress, engine):
    """The batch as single runs, each by the loop of its single run (module docstring)."""
    n = scenario.simulation.n_steps
    start = _time.perf_counter()
    # each member's full log is decimated as soon as it is done and then dropped: a chunk of 500 40-s runs
    # held whole was 11 GB (a worker was killed for it); a copy, since a slice would keep the whole log alive
    summaries, failures, done, kept = [], [], [], []
    layout = plant = None
    for i in range(runs.n):
        member = simulate(runs.member_scenario(scenario, i), engine=engine)
        if layout is None:
            layout, plant = member.layout, member.plant
        summaries.append(member.summary())
        failures.append(member.failure)
        done.append(member.samples)
        kept.append(None if log_every is None else member.log[:: int(log_every)].copy())
        del member
        if progress is not None:
            progress(((i + 1) * (n + 1)) // runs.n, n + 1)
    wall = _time.perf_counter() - start
    log = log_samples = None
    if log_every is not None:
        log_samples = np.arange(0, n + 1, int(log_every))
        log = np.zeros((log_samples.size, layout.width, runs.n))
        for i, rows in enumerate(kept):
            log[: rows.shape[0], :, i] = rows
    return BatchResults(
        runs=runs,
        summaries=summaries,
        failures=failures,
        done=np.array(done, dtype=np.int64),
        log=log,
        log_samples=log_samples,
        layout=layout,
        scenario=scenario.to_dict(),
        log_every=None if log_every is None else int(log_every),
        wall_time_s=wall,
        engine=engine,
        plant=plant,
    )
