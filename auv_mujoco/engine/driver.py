"""One driver for the compiled loop: a single run is a batch of one, on every plant stage.

The compiled loop (``auv_mujoco.engine.kernel``, or its copy for a plugin's kernels,
``auv_mujoco.engine.loops``) advances N runs by a window of samples at a time and
writes each sample's log row.  This module is the one place that

* sets up the per-run state of a plant stage (:class:`AnalyticStage`: the
  5-DOF plant, N runs per call; :class:`MujocoStage`: one mjData stepped by
  ``mj_step`` from compiled code; :class:`RemusStage`: REMUS 100's 15-state
  run with its current drawn per sample),
* walks the windows (:func:`drive`), reports progress and stops when every
  run has failed,
* hands each window's rows to a recorder, which decides what is kept:
  :class:`FullLog` (every row: a single run's ``Results``) or the batch's
  reductions and decimated log (``batch.BatchRecorder``),
* decodes the failures (:meth:`Stage.failure`, one message per cause).

Which stage runs is the plant's answer to ``Plant.compiled_loop(scenario)``
(``simulation.compiled_loop``), never its type.
"""

from __future__ import annotations

import contextlib
import time as _time

import numpy as np

from ..base.errors import SimulationFailure
from ..components.current import CurrentProcess
from ..components.uncertainty import UncertaintyStream
from ..core.layout import REMUS_SERIES, column_layout
from .kernel import STOPPED
from .metrics import path_distance
from .results import Results

CHUNK = 4096
"""Samples per call of the compiled loop in a single run (progress is reported between calls)."""


class Stage:
    """A plant stage of the compiled loop with the state of its runs (see the module docstring)."""

    plant_label = "AnalyticPlant"
    extra_series: tuple = ()
    status: np.ndarray  # (runs, 3): code, sample, channel of each run's failure (code 0: none)

    def session(self):
        """The context the runs step in (MuJoCo: its callbacks installed)."""
        return contextlib.nullcontext()

    def run(self, k0: int, k1: int, deltas, rows) -> None:
        """Samples k0 ... k1 - 1 of every run not failed yet, rows (runs, >= k1 - k0, columns) written."""
        raise NotImplementedError

    def done(self, n_samples: int) -> np.ndarray:
        """Samples logged per run: all, k for a controller failure at k, k + 1 for a plant failure (code >= 100)."""
        code, k = self.status[:, 0], self.status[:, 1]
        return np.where(code == 0, n_samples, np.where(code >= 100, k + 1, k)).astype(np.int64)

    def failure(self, r: int, dt: float) -> dict | None:
        """Run r's failure as ``Results.failure`` (None if it has not failed)."""
        raise NotImplementedError

    def all_failed(self) -> bool:
        return bool((self.status[:, 0] != 0).all())


class AnalyticStage(Stage):
    """The analytic 5-DOF plant (``kernel.run_chunk``): N runs per call."""

    def __init__(self, module, lk, controller_spec, trigger_spec, eta0, nu0, phases, plant_spec=None):
        self.lk = lk
        reason = {} if plant_spec is None else {"plant_reason": plant_spec.failure_reason}
        self.state = module.LoopState(controller_spec, trigger_spec, eta0, nu0, phases, **reason)
        self.status = self.state.status

    def run(self, k0, k1, deltas, rows):
        self.state.run(self.lk, k0, k1, deltas, rows)

    def failure(self, r, dt):
        return self.state.failure(r, dt)


class MujocoStage(AnalyticStage):
    """The MuJoCo plant (``kernel.run_mujoco_chunk``): one run, its mjData stepped from compiled code,
    MuJoCo calling the compiled hydrodynamics."""

    plant_label = "MujocoPlant"

    def __init__(self, module, lk, controller_spec, trigger_spec, scenario, plant, state=None):
        """``state``: None, the run from the scenario's start (the plant reset there); else the plant's state
        (10) at the sample the run goes on from, the plant's mjData left as it is (a planned capture's
        handover: ``simulation.simulate_capture``)."""
        initial = scenario.initial
        eta0, nu0 = (initial.eta, initial.nu) if state is None else (state[:5], state[5:])
        super().__init__(module, lk, controller_spec, trigger_spec, [eta0], [nu0], [float(scenario.disturbance.phase)])
        self.module = module
        self.plant = plant
        if state is None:
            plant.reset(initial.eta, initial.nu, 0.0)

    def session(self):
        return self.plant.hooks()

    def run(self, k0, k1, deltas, rows):
        s, stepper = self.state, self.plant.stepper
        self.module.run_mujoco_chunk(
            self.lk,
            stepper.kernel,
            stepper.mj_step,
            stepper.hp,
            k0,
            k1,
            s.states,
            s.controller,
            s.trigger,
            s.saturated,
            deltas,
            s.status,
            rows,
        )

    def failure(self, r, dt):
        from ..components.plants.mujoco_check import check_data  # mujoco: imported where a MuJoCo plant runs

        failure = self.state.failure(r, dt)
        if failure is not None and failure["channel"] == "plant":
            plant = self.plant
            warned = self.status[0, 0] == self.module.MUJOCO_WARNING
            try:  # the plant's own message (MuJoCo's warning text, the state that failed)
                check_data(plant.data, plant._warnings, plant._messages if warned else ())
            except SimulationFailure as err:
                failure["reason"] = err.reason
        return failure


class RemusStage(Stage):
    """REMUS 100 on the analytic plant (``kernel.remus_chunk``): one run of 15 states (eta, nu of 6 DOF and
    the three actuators); the current's velocity is drawn per sample in Python (``current.CurrentProcess``)."""

    plant_label = "RemusAnalyticPlant"
    extra_series = REMUS_SERIES

    def __init__(self, module, lk, controller_spec, trigger_spec, scenario):
        from ..components.plants.remus_ode import full_state
        from ..components.vehicles.remus100 import build_model

        sim = scenario.simulation
        self.module, self.lk = module, lk
        self.model = build_model(scenario.remus100, scenario.actuators)
        self.current = CurrentProcess(scenario.current, sim.dt, sim.seed)
        self.s = full_state(scenario, scenario.initial.eta, scenario.initial.nu, scenario.initial.actuators)
        self.cs = np.zeros(tuple(controller_spec.state_shape))
        self.ts = np.array(trigger_spec.initial_state, dtype=float)
        self.saturated = np.zeros(3, dtype=np.bool_)
        self.status = np.zeros((1, 3), dtype=np.int64)
        self.u_floor = float(scenario.actuators.allocation_min_speed)
        self.h, self.substeps = sim.dt / sim.substeps, int(sim.substeps)
        self.reason = controller_spec.failure_reason

    def run(self, k0, k1, deltas, rows):
        currents = np.empty((k1 - k0, 3))
        for i in range(k1 - k0):
            currents[i] = self.current.ned
            self.current.step()
        self.module.remus_chunk(
            self.lk,
            k0,
            k1,
            self.s,
            self.cs,
            self.ts,
            self.saturated,
            deltas[0],
            self.status[0],
            rows[0],
            self.model.c,
            self.model.mats,
            currents,
            self.current.profile,
            self.u_floor,
            self.h,
            self.substeps,
        )

    def failure(self, r, dt):
        code, k, channel = (int(x) for x in self.status[0])
        if code == 0:
            return None
        m, s = self.module, self.s
        if code in (m.REMUS_DIVERGED, m.REMUS_PITCH):
            reason = (
                f"non-finite (diverged) state {s.tolist()}"
                if code == m.REMUS_DIVERGED
                else f"pitch theta = {s[4]:.4f} rad reached +-pi/2 (Euler angles singular)"
            )
            return {"time": (k + 1) * dt, "channel": "plant", "reason": reason}
        return {"time": k * dt, "channel": "uqr"[channel], "reason": self.reason(code)}


def single_run_stage(chosen, scenario, module, plant=None) -> Stage:
    """The stage of ``chosen`` (``simulation.CompiledRun``) set up for the scenario's own run."""
    loop, controller_spec, trigger_spec = chosen.loop, chosen.controller, chosen.trigger
    if loop == "remus100-analytic":
        from ..components.plants import ode

        # the controller's plant-model entry is unread here (REMUS's own plant runs)
        paper = scenario.with_overrides(
            [("vehicle.model", "paper-5dof"), ("current.speed", 0.0), ("current.variation", "none")]
        )
        lk = module.loop_kernel(scenario, controller_spec, trigger_spec, plant=ode.plant_kernel(paper))
        return RemusStage(module, lk, controller_spec, trigger_spec, scenario)
    if loop == "mujoco-5dof":
        lk = module.loop_kernel(scenario, controller_spec, trigger_spec)
        return MujocoStage(module, lk, controller_spec, trigger_spec, scenario, plant)
    lk = module.loop_kernel(scenario, controller_spec, trigger_spec, plant=chosen.plant.params)
    initial = scenario.initial
    eta0, nu0, phases = [initial.eta], [initial.nu], [float(scenario.disturbance.phase)]
    return AnalyticStage(module, lk, controller_spec, trigger_spec, eta0, nu0, phases, chosen.plant)


class FullLog:
    """The recorder of a single run: every row, written by the loop straight into the log."""

    def __init__(self, n_samples: int, width: int):
        self.log = np.zeros((1, n_samples, width))

    def buffer(self, k0, k1):
        return self.log[:, k0:k1]

    def add(self, k0, rows, done):
        pass


class OffPathAfter:
    """A stop rule for :func:`drive`: a run farther than ``band`` from p_h at a logged time after ``t`` is
    stopped at the end of that window (status ``kernel.STOPPED``, its samples up to there logged).  The capture's
    prediction (``capture.settling_alone``) asks only whether the controller alone is on p_h by the latest arrival
    ``t``: its distance settling, the last time it is off p_h (``metrics.last_exceedance``, the same distance,
    computed alike), is then later than ``t`` whatever follows, and the rest of a 40-s run is not flown."""

    def __init__(self, t: float, band: float, layout):
        self.t, self.band = float(t), float(band)
        self.time, self.eta, self.ref = (layout.slice(name) for name in ("time", "eta", "reference"))

    @classmethod
    def at(cls, t: float | None, scenario, layout) -> OffPathAfter | None:
        """The rule at ``t`` (s) with the scenario's ``metrics.distance_band``; None where ``t`` is None."""
        return None if t is None else cls(t, scenario.metrics.distance_band, layout)

    def __call__(self, stage: Stage, k_end: int, rows) -> None:
        """After the window of ``rows`` (runs, K, columns), which ends before sample ``k_end``."""
        times = rows[:, :, self.time].reshape(rows.shape[0], -1)
        if not (times > self.t).any():
            return
        runs, window = rows.shape[0], rows.shape[1]
        position, ref = rows[:, :, self.eta][:, :, :3], rows[:, :, self.ref][:, :, :3]
        distance = path_distance(position.reshape(-1, 3), ref.reshape(-1, 3)).reshape(runs, window)
        off = ((distance > self.band) & (times > self.t)).any(axis=1)
        for r in np.flatnonzero(off & (stage.status[:, 0] == 0)):  # a run failed in this window keeps its failure
            stage.status[r] = (STOPPED, k_end, 0)


def drive(stage: Stage, uncertainty, n_samples: int, recorder, window: int, progress=None, first: int = 0,
          stop: OffPathAfter | None = None) -> float:  # fmt: skip
    """Samples ``first`` ... n_samples - 1 of the stage's runs, ``window`` at a time, each window's rows handed
    to ``recorder`` (and to ``stop``, which may stop runs); returns the loop's wall time (s)."""
    start = _time.perf_counter()
    with stage.session():
        for k0 in range(first, n_samples, window):
            k1 = min(n_samples, k0 + window)
            rows = recorder.buffer(k0, k1)
            stage.run(k0, k1, uncertainty.rows(k0, k1), rows)
            if stop is not None:  # before the recorder, which is told how many samples each run logged
                stop(stage, k1, rows[:, : k1 - k0])
            recorder.add(k0, rows[:, : k1 - k0], stage.done(n_samples))
            if progress is not None:
                progress(k1, n_samples)
            if stage.all_failed():
                break
    return _time.perf_counter() - start


def run_single(
    chosen, scenario, module, controller, plant=None, progress=None, handover=None, stop_off_path_after=None
):
    """One run of ``scenario`` on the compiled loop ``module`` as ``chosen`` (``simulation.CompiledRun``)
    says: its full log.  ``handover`` = (k, state, head): the rest of a planned capture's run on the analytic
    5-DOF or the MuJoCo stage, samples k ... N from the plant ``state`` (10) at k (MuJoCo: ``plant``'s mjData
    as the flight left it), the controller and the trigger fresh on a clock started there
    (``kernel.loop_kernel``'s ``clock_start``), after the rows ``head`` logged for samples 0 ... k - 1 (the
    capture's flight; ``simulation.simulate_capture``).  ``stop_off_path_after``: :class:`OffPathAfter` at this
    time (s), with the scenario's distance band."""
    sim = scenario.simulation
    n_samples, dt = sim.n_steps + 1, sim.dt
    first = 0
    if handover is None:
        stage = single_run_stage(chosen, scenario, module, plant)
    else:
        first, state, head = handover
        state = np.asarray(state, float)
        if chosen.loop == "mujoco-5dof":
            lk = module.loop_kernel(scenario, chosen.controller, chosen.trigger, clock_start=first)
            stage = MujocoStage(module, lk, chosen.controller, chosen.trigger, scenario, plant, state)
        else:
            lk = module.loop_kernel(scenario, chosen.controller, chosen.trigger, plant=chosen.plant.params,
                                    clock_start=first)  # fmt: skip
            stage = AnalyticStage(module, lk, chosen.controller, chosen.trigger, [state[:5]], [state[5:]],
                                  [float(scenario.disturbance.phase)], chosen.plant)  # fmt: skip
    layout = column_layout(controller.DIAGNOSTICS, stage.extra_series)
    recorder = FullLog(n_samples, layout.width)
    uncertainty = UncertaintyStream(scenario.uncertainty.mode, scenario.uncertainty.delta, sim.seed)
    if first > 0:
        recorder.log[0, :first] = head[:first]
        uncertainty.rows(0, first)  # the flight's draws, passed over: random Delta is drawn in sample order
    stop = OffPathAfter.at(stop_off_path_after, scenario, layout)
    wall = drive(stage, uncertainty, n_samples, recorder, CHUNK, progress, first=first, stop=stop)
    done = int(stage.done(n_samples)[0])
    if progress is not None:
        progress(done, n_samples)
    return Results(
        log=recorder.log[0, :done],
        layout=layout,
        scenario=scenario.to_dict(),
        failure=stage.failure(0, dt),
        wall_time_s=wall,
        plant=stage.plant_label,
        extra={"engine": "compiled"},
    )
