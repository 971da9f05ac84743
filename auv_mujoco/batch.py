"""N independent closed-loop runs at once: the loop of ``simulation.simulate`` over arrays.

The per-sample blocks (LOS (10)-(16), bound (23), transform (24), virtual
control (36), filter (38)-(40), H-infinity law (47), trigger (48)-(51),
saturation (6), plant (4)-(5) by RK4) are the *same functions* a single run
calls, with the array namespace :data:`auv_mujoco.xp.ARRAY`: every channel
value is a numpy array of shape (N,), one entry per run.  The loop below
mirrors :func:`auv_mujoco.simulation.simulate` statement for statement:

    reference -> controller.compute -> trigger.update -> saturation (6) of the
    held value -> log -> plant.advance

What may differ between the runs of one batch (a :class:`RunSet`): the
initial state, the uncertainty seed and the disturbance phase -- the values
the blocks broadcast.  Everything else (gains, T_c, limits, the disturbance
scale...) is shared: a sweep over scenario keys runs one batch per grid
point (``auv_mujoco.sweep``), so no block ever has to accept a per-run gain.

Failures keep the single run's semantics per run: a run whose controller
fails at sample k (the controller's ``FailureCheck``, or a non-finite value
in one channel's computation) stops at time k dt with samples 0..k-1
logged; a run whose plant state becomes non-finite or reaches
|theta| = pi/2 stops at (k+1) dt with sample k logged.  A failed run keeps
being computed (its entries turn into NaN harmlessly, numpy being
element-wise) but is masked out of every metric and of its log.  One
difference: where Python's ``math`` raises (``OverflowError``,
``ZeroDivisionError``), numpy returns inf/NaN; the batch catches that as a
non-finite value in the same channel at the same sample, so failure time and
channel agree with the single run but the ``reason`` text may not.

Memory: the full-rate quantities the summary needs are reduced in windows
of :data:`WINDOW` samples (vectorised over samples and runs) and discarded;
only the trigger flags are kept at full rate (1 byte per run, channel and
sample, for the median inter-event time) and the full log row is kept every
``log_every`` samples.  N = 1000 runs of 40 s with ``log_every = 100``, in
chunks of 500 on two workers, peaked at 0.39 GB per worker and 0.52 GB in
the parent that gathers the logs (``benchmarks/bench_batch.py`` prints it).

The per-run summaries are those of :func:`auv_mujoco.metrics.summarize`,
computed from these reductions; ``tests/test_batch.py`` checks them against
``summarize`` of the single runs.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, replace

import numpy as np

from .errors import ScenarioError
from .metrics import CHANNELS, build_summary, path_turns
from .metrics import json_float as _f
from .results import Results, column_layout
from .simulation import make_controller, make_plant, make_trigger
from .uncertainty import UncertaintyStream
from .xp import ARRAY, SCALAR

WINDOW = 256
"""Samples per reduction window (a few MB per 1000 runs)."""

HALF_PI = 1.5707963267948966
CHANNEL_INDEX = {"u": 0, "q": 1, "r": 2, "plant": 3}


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
        return cls(np.tile(np.array(scenario.initial.eta, float), (n, 1)),
                   np.tile(np.array(scenario.initial.nu, float), (n, 1)),
                   np.full(n, scenario.simulation.seed, dtype=np.int64),
                   np.full(n, float(scenario.disturbance.phase)),
                   np.arange(start, start + n))

    def take(self, sl) -> "RunSet":
        return RunSet(self.eta0[sl], self.nu0[sl], self.seed[sl], self.phase[sl], self.index[sl])

    def overrides(self, i: int) -> list:
        """The ``--set`` overrides that make run i a single-run scenario."""
        return [("initial.eta", [float(x) for x in self.eta0[i]]),
                ("initial.nu", [float(x) for x in self.nu0[i]]),
                ("simulation.seed", int(self.seed[i])),
                ("disturbance.phase", float(self.phase[i]))]

    def member_scenario(self, scenario, i: int):
        """The scenario that ``simulate`` runs to reproduce batch member i."""
        return scenario.with_overrides(self.overrides(i))


class _Reductions:
    """Window-wise reductions of the full-rate series that ``summarize`` reads."""

    def __init__(self, n_runs, n_samples, dt, Tc, band, eta0, distance_band=0.1):
        N = n_runs
        self.N, self.dt, self.n_samples = N, dt, n_samples
        # summarize's "after T_c": t >= T_c - 1e-12 with t = k dt
        k_tc = 0
        while k_tc < n_samples and not k_tc * dt >= Tc - 1e-12:
            k_tc += 1
        self.k_tc = k_tc
        self.band = np.asarray(band, float)[None, :, None]
        shape = (WINDOW, 3, N)
        self.delta = np.zeros(shape)
        self.bound = np.zeros(shape)
        self.applied = np.zeros(shape)
        self.saturated = np.zeros(shape, dtype=bool)
        self.pos = np.zeros(shape)
        self.surge = np.zeros((WINDOW, N))
        self.psi = np.zeros((WINDOW, N))
        self.fired = np.zeros((n_samples, 3, N), dtype=bool)
        z3 = lambda: np.zeros((3, N))  # noqa: E731
        self.sum_abs, self.sum_tabs, self.energy, self.tv = z3(), z3(), z3(), z3()
        self.max_after = np.full((3, N), -np.inf)
        self.last_outside = np.full((3, N), -1, dtype=np.int64)
        self.violations = np.zeros((3, N), dtype=np.int64)
        self.sat_count = np.zeros((3, N), dtype=np.int64)
        self.reverse_after = np.zeros(N, dtype=np.int64)
        self.dist_sum = np.zeros(N)
        self.dist_sum_after = np.zeros(N)
        self.dist_max_after = np.full(N, -np.inf)
        self.distance_band = float(distance_band)
        self.dist_last_outside = np.full(N, -1, dtype=np.int64)
        self.prev_applied = None
        self.psi_first = np.array(eta0[:, 4], float)
        self.psi_last = np.array(eta0[:, 4], float)
        self.k0 = 0
        self.fill = 0

    def push(self, k, delta, bound, applied, saturated, fired, eta, u, ref_p):
        j = self.fill
        for i in range(3):
            self.delta[j, i] = delta[i]
            self.bound[j, i] = bound[i]
            self.applied[j, i] = applied[i]
            self.saturated[j, i] = saturated[i]
            self.fired[k, i] = fired[i]
            self.pos[j, i] = eta[i] - ref_p[i]
        self.psi[j] = eta[4]
        self.surge[j] = u
        self.fill = j + 1

    def flush(self, done):
        """Reduce the window; ``done`` (N,): samples logged per run so far."""
        w = self.fill
        if w == 0:
            return
        k = self.k0 + np.arange(w)
        valid = k[:, None] < done[None, :]
        v3 = valid[:, None, :]
        t = k * self.dt
        absd = np.abs(self.delta[:w])
        absd_v = np.where(v3, absd, 0.0)
        self.sum_abs += absd_v.sum(axis=0)
        self.sum_tabs += (absd_v * t[:, None, None]).sum(axis=0)
        after = k >= self.k_tc
        if after.any():
            self.max_after = np.maximum(self.max_after, np.where(v3 & after[:, None, None], absd, -np.inf).max(axis=0))
        outside = (absd > self.band) & v3
        any_out = outside.any(axis=0)
        last = w - 1 - np.argmax(outside[::-1], axis=0)
        self.last_outside = np.where(any_out, self.k0 + last, self.last_outside)
        self.violations += ((absd >= self.bound[:w]) & v3).sum(axis=0)
        a = self.applied[:w]
        self.energy += np.where(v3, a * a, 0.0).sum(axis=0)
        prev = a[:1] if self.prev_applied is None else self.prev_applied[None]
        step = np.abs(np.diff(np.concatenate([prev, a]), axis=0))
        self.tv += np.where(v3, step, 0.0).sum(axis=0)
        self.prev_applied = a[w - 1].copy()
        self.sat_count += (self.saturated[:w] & v3).sum(axis=0)
        va = valid & after[:, None]
        self.reverse_after += ((self.surge[:w] < 0) & va).sum(axis=0)
        dist = np.sqrt((self.pos[:w] ** 2).sum(axis=1))
        self.dist_sum += np.where(valid, dist, 0.0).sum(axis=0)
        self.dist_sum_after += np.where(va, dist, 0.0).sum(axis=0)
        if after.any():
            self.dist_max_after = np.maximum(self.dist_max_after, np.where(va, dist, -np.inf).max(axis=0))
        far = (dist > self.distance_band) & valid
        far_any = far.any(axis=0)
        far_last = w - 1 - np.argmax(far[::-1], axis=0)
        self.dist_last_outside = np.where(far_any, self.k0 + far_last, self.dist_last_outside)
        # the last logged yaw of each run
        n_valid = valid.sum(axis=0)
        has = n_valid > 0
        self.psi_last = np.where(has, self.psi[np.maximum(n_valid - 1, 0), np.arange(self.N)], self.psi_last)
        self.k0 += w
        self.fill = 0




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
    ref_all = np.stack(reference.sample(ARRAY, times).p, axis=1)
    turns_cache = {}
    Tc = float(scenario_dict.get("controller", {}).get("Tc", 5.0))
    band = scenario_dict.get("metrics", {}).get("settle_band", [0.1, 0.05, 0.05])
    out = []
    for r in range(red.N):
        n = int(done[r])
        n_after = max(0, n - red.k_tc)
        if n not in turns_cache:
            turns_cache[n] = path_turns(_ReferenceLog(ref_all[:n]))
        fired = red.fired[:n, :, r]
        triggers = fired.sum(axis=0)
        iets = [np.diff(times[:n][fired[:, i]]) for i in range(3)]

        if n:
            mean_abs = red.sum_abs[:, r] / n
            iae = red.sum_abs[:, r] * dt
            itae = red.sum_tabs[:, r] * dt
            energy = red.energy[:, r] * dt
            tv = red.tv[:, r]
            settle = []
            for i in range(3):
                last = int(red.last_outside[i, r])
                settle.append(0.0 if last < 0 else (None if last == n - 1 else float(times[last])))
            last = int(red.dist_last_outside[r])
            dist_settle = 0.0 if last < 0 else (None if last == n - 1 else float(times[last]))
        else:
            mean_abs = iae = itae = energy = tv = settle = [None] * 3
            dist_settle = None
        max_after = red.max_after[:, r] if n_after else [None] * 3
        violations = red.violations[:, r] if n else np.zeros(3, int)
        summary = build_summary(
            failure=failures[r], n=n, duration=_f((n - 1) * dt) if n else 0.0, Tc=Tc, band=band,
            mean_abs=mean_abs, max_after=max_after, settle=settle, violations=violations, triggers=triggers,
            saturated_fraction=red.sat_count[:, r] / n if n else [None] * 3,
            reverse_after=_f(red.reverse_after[r] / n_after) if n_after else None,
            net_yaw=_f((red.psi_last[r] - red.psi_first[r]) / (2 * np.pi)) if n else 0.0,
            reference_turns=turns_cache[n],
            distance=(_f(red.dist_sum[r] / n) if n else None,
                      _f(red.dist_sum_after[r] / n_after) if n_after else None,
                      _f(red.dist_max_after[r]) if n_after else None, dist_settle),
            iae=iae, itae=itae, energy=energy, tv=tv, inter_events=iets,
            wall_time_s=wall_share, plant=plant_name)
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
    log: np.ndarray | None          # (n_logged, width, N) or None
    log_samples: np.ndarray | None  # sample index of each logged row
    layout: object
    scenario: dict
    log_every: int | None
    wall_time_s: float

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
        return DecimatedResults(log=np.ascontiguousarray(self.log[rows, :, i]), layout=self.layout, scenario=scen,
                                failure=self.failures[i], wall_time_s=self.wall_time_s / self.n,
                                plant="AnalyticPlant",
                                extra={"log_every": self.log_every, "summary": self.summaries[i]})


# Where the paper controller's single run raises on an arithmetic error, by
# the first diagnostic of the channel that is non-finite (paper.py's stages).
_STAGES = (("widening", "bound (23)"), ("bound", "bound (23)"), ("bound_rate", "bound (23)"),
           ("xi", "transform (24)"), ("alpha", "virtual control (36)"), ("alpha_c", "filter (38)-(40)"),
           ("velocity_error", "filter (38)-(40)"))


def _nonfinite_stage(diagnostics, out, i, r):
    for name, stage in _STAGES:
        if name in diagnostics:
            value = np.asarray(out.diagnostics[diagnostics.index(name)][i])
            if not np.isfinite(value[r] if value.ndim else value):
                return stage
    return None


def _channel_values(out, i, watched):
    """Channel i's command and its entries of the watched diagnostics (those
    the summary reads); NaN or inf in any of them ends the run."""
    return [out.command[i]] + [out.diagnostics[j][i] for j in watched]


def simulate_batch(scenario, runs: RunSet | None = None, log_every: int | None = 100,
                   progress=None) -> BatchResults:
    """Run the batch ``runs`` (default: one nominal run) of ``scenario``.

    ``log_every``: keep the full log row every this many samples (1: every
    sample, as ``simulate`` does; None: no log, summaries only).  Never
    raises :class:`~auv_mujoco.errors.SimulationFailure`: each run's failure
    is in ``failures[i]`` (the dict of ``Results.failure``).
    """
    if scenario.plant.name != "ode":
        raise ScenarioError("plant.name", scenario.plant.name,
                            "'ode': batches run on the analytic plant (a MuJoCo model steps one run at a time)")
    if log_every is not None and (isinstance(log_every, bool) or int(log_every) < 1):
        raise ScenarioError("log_every", log_every, "a whole number of samples >= 1, or None for no log")
    runs = runs if runs is not None else RunSet.nominal(scenario, 1)
    N = runs.n
    sim = scenario.simulation
    dt, n = sim.dt, sim.n_steps
    lim_u, lim_q, lim_r = scenario.actuators.limits
    # The per-run disturbance phase goes into the plant's right-hand side as an
    # array (paper_disturbance broadcasts); the frozen dataclass is not
    # re-validated, the draws were.
    phase = runs.phase.astype(float)
    # a phase shared by every run stays a float: scalar trig in the plant
    phase = float(phase[0]) if N and np.all(phase == phase[0]) else phase
    batch_scenario = replace(scenario, disturbance=replace(scenario.disturbance, phase=phase))
    plant = make_plant(batch_scenario, xp=ARRAY)
    controller = make_controller(scenario, xp=ARRAY, n_runs=N)
    trigger = make_trigger(scenario, xp=ARRAY)
    uncertainty = UncertaintyStream(scenario.uncertainty.mode, scenario.uncertainty.delta,
                                    [int(s) for s in runs.seed], "array")
    reference = scenario.reference
    layout = column_layout(controller.DIAGNOSTICS)
    names = layout.names
    i_delta = controller.DIAGNOSTICS.index("delta") if "delta" in names else controller.DIAGNOSTICS.index("los")
    i_bound = controller.DIAGNOSTICS.index("bound") if "bound" in names else None
    watched = [i_delta] + ([i_bound] if i_bound is not None else [])
    scenario_dict = scenario.to_dict()
    red = _Reductions(N, n + 1, dt, float(scenario_dict.get("controller", {}).get("Tc", 5.0)),
                      scenario.metrics.settle_band, runs.eta0, scenario.metrics.distance_band)
    if log_every is not None:
        log_samples = np.arange(0, n + 1, int(log_every))
        log = np.zeros((log_samples.size, layout.width, N))
    else:
        log_samples = log = None
    state = plant.reset(tuple(runs.eta0[:, j].astype(float) for j in range(5)),
                        tuple(runs.nu0[:, j].astype(float) for j in range(5)), 0.0)
    controller.reset()
    trigger.reset()
    checks = getattr(controller, "failures", None)
    saturated = (np.zeros(N, bool),) * 3
    failed = np.zeros(N, bool)
    done = np.full(N, n + 1, dtype=np.int64)
    fail_time = np.full(N, np.nan)
    fail_channel = np.full(N, "", dtype=object)
    fail_reason = np.full(N, "", dtype=object)
    zeros = np.zeros(N)

    def record(new, k_done, time, channel, reason_of):
        """Runs ``new`` stop: ``k_done`` samples logged; ``reason_of(r)`` per run."""
        nonlocal failed
        for r in np.nonzero(new)[0]:
            fail_reason[r] = reason_of(r)
        done[new] = k_done
        fail_time[new] = time
        fail_channel[new] = channel
        failed = failed | new

    start = _time.perf_counter()
    tick = max(1, (n + 1) // 100)
    j_log = 0
    with np.errstate(all="ignore"):
        for k in range(n + 1):
            t = k * dt
            ref = reference.sample(SCALAR, t)
            out = controller.compute(t, state.eta, state.nu, ref, saturated)
            # Controller failures at sample k: the run stops at k dt, sample k not logged.
            bad_any = None
            total = zeros
            for i in range(3):
                for v in _channel_values(out, i, watched):
                    total = total + v
            if checks is not None and checks.failed.any():
                bad_any = checks.failed & ~failed
            nonfinite = ~np.isfinite(total) & ~failed
            if nonfinite.any() or (bad_any is not None and bad_any.any()):
                for i, ch in enumerate(CHANNELS):
                    s = zeros
                    for v in _channel_values(out, i, watched):
                        s = s + v
                    by_check = (checks.failed & (checks.channel == ch)) if checks is not None else np.zeros(N, bool)
                    new = (by_check | ~np.isfinite(s)) & ~failed
                    if new.any():
                        def reason_of(r, i=i, ch=ch, by_check=by_check):
                            stage = _nonfinite_stage(controller.DIAGNOSTICS, out, i, r)
                            if by_check[r] and not (stage and checks.reason[r].startswith("non-finite")):
                                return checks.reason[r]
                            return (f"{stage or 'channel ' + ch}: non-finite value (numpy overflow or "
                                    f"division by zero, where a single run raises)")

                        record(new, k, t, ch, reason_of)
                if checks is not None:
                    checks.failed |= failed  # a masked run never records a later failure
            held, fired, internal = trigger.update(k, t, out)
            h_u, h_q, h_r = held
            # saturation (6) on the held command
            a_u = np.minimum(np.maximum(h_u, -lim_u), lim_u)  # = the scalar branches, NaN kept
            a_q = np.minimum(np.maximum(h_q, -lim_q), lim_q)
            a_r = np.minimum(np.maximum(h_r, -lim_r), lim_r)
            applied = (a_u, a_q, a_r)
            saturated = (a_u != h_u, a_q != h_q, a_r != h_r)
            delta = uncertainty.draw(k)
            diag = out.diagnostics
            red.push(k, diag[i_delta], diag[i_bound] if i_bound is not None else (np.inf,) * 3, applied, saturated,
                     fired, state.eta, state.nu[0], ref.p)
            if log is not None and j_log < log_samples.size and log_samples[j_log] == k:
                row = ((t,) + state.eta + state.nu + ref.p + out.target + sum(diag, ()) + out.command + held
                       + applied + fired + internal + saturated + delta)
                dest = log[j_log]
                for c, value in enumerate(row):
                    dest[c] = value
                j_log += 1
            if k < n:
                state = plant.advance(applied, delta)
                s = state.eta + state.nu
                total = s[0]
                for v in s[1:]:
                    total = total + v
                bad_state = ~np.isfinite(total)
                bad_pitch = ~(np.abs(s[3]) < HALF_PI)
                new = (bad_state | bad_pitch) & ~failed
                if new.any():
                    def reason_of(r, s=s, bad_state=bad_state):
                        sr = tuple(float(x[r]) for x in s)  # the single run's message, same formatting
                        return (f"non-finite state {sr}" if bad_state[r] else
                                f"pitch theta = {sr[3]:.4f} rad reached +-pi/2 (Assumption 4)")

                    # the plant fails over sample k: time (k+1) dt, sample k logged
                    record(new, k + 1, (k + 1) * dt, "plant", reason_of)
                    if checks is not None:
                        checks.failed |= failed
            if red.fill == WINDOW or k == n:
                red.flush(done)
            if progress is not None and k % tick == 0:
                progress(k + 1, n + 1)
    wall = _time.perf_counter() - start
    if progress is not None:
        progress(n + 1, n + 1)
    failures = [None if not failed[r] else
                {"time": float(fail_time[r]), "channel": str(fail_channel[r]), "reason": str(fail_reason[r])}
                for r in range(N)]
    summaries = _summaries(red, done, failures, scenario_dict, reference, wall / N, type(plant).__name__)
    return BatchResults(runs=runs, summaries=summaries, failures=failures, done=done, log=log,
                        log_samples=log_samples, layout=layout, scenario=scenario_dict,
                        log_every=None if log_every is None else int(log_every), wall_time_s=wall)
