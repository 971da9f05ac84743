"""Open-loop runs: a vehicle driven by actuator commands read from a CSV.

REMUS 100 (``vehicle.model = "remus100"``) takes ``t, delta_r, delta_s, n``
(s, rad, rad, rpm); the paper's vehicle takes ``t, tau_u, tau_q, tau_r``
(s, N, N m, N m), clipped to ``actuators.limits``.  Each row is held until
the next row's time (zero-order hold); the run starts at the first row's
time from the scenario's initial state and gives one trajectory row at each
input row's time, in NED: ``t, x, y, z, phi, theta, psi, u, v, w, p, q, r``.
The paper's 5-DOF vehicles have phi = 0 and p = 0 ('paper-5dof': Eq. (5)
drops it) or p = -r tan(theta) ('roll-constrained': the body's roll rate).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.atomic import replacing
from ..base.errors import ScenarioError, SimulationFailure
from ..base.limits import OPENLOOP_STEPS
from ..components.uncertainty import UncertaintyStream

REMUS_COLUMNS = ("t", "delta_r", "delta_s", "n")
PAPER_COLUMNS = ("t", "tau_u", "tau_q", "tau_r")
TRAJECTORY_COLUMNS = ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
MAX_ROWS = 10**7


def input_columns(scenario) -> tuple:
    return REMUS_COLUMNS if scenario.vehicle_model == "remus100" else PAPER_COLUMNS


@dataclass(frozen=True)
class Inputs:
    t: np.ndarray  # row times (s)
    u: np.ndarray  # rows x 3 commands
    steps: np.ndarray  # sampling periods each row is held (the last: 0)


def read_inputs(path, scenario) -> Inputs:
    """The CSV validated against the scenario: exact column names (any order),
    finite numbers, strictly increasing times, each hold a whole number of
    simulation.dt.  Raises :class:`ScenarioError` naming the row and column."""
    columns = input_columns(scenario)
    label = "--inputs"
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(label, str(path), "an existing CSV file")
    try:
        with p.open(newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise ScenarioError(label, str(path), f"a readable UTF-8 CSV file ({err})") from None
    rows = [r for r in rows if r and any(x.strip() for x in r)]
    if not rows:
        raise ScenarioError(label, str(path), "a header " + ",".join(columns) + " and at least one row")
    header = tuple(x.strip() for x in rows[0])
    if sorted(header) != sorted(columns):
        raise ScenarioError(
            f"{label} header",
            ",".join(header),
            f"the columns {','.join(columns)} for vehicle.model = {scenario.vehicle_model!r}",
        )
    if len(rows) < 2:
        raise ScenarioError(label, str(path), "at least one data row after the header")
    if len(rows) - 1 > MAX_ROWS:
        raise ScenarioError(label, str(path), f"at most {MAX_ROWS} rows")
    order = [header.index(c) for c in columns]
    data = np.empty((len(rows) - 1, 4))
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ScenarioError(f"{label} line {i}", ",".join(row), f"{len(header)} fields")
        for j, col in enumerate(order):
            text = row[col].strip()
            try:
                x = float(text)
            except ValueError:
                x = math.nan
            if not math.isfinite(x):
                raise ScenarioError(f"{label} line {i}, column {columns[j]}", text, "a finite number")
            data[i - 2, j] = x
    t = data[:, 0]
    dt = scenario.simulation.dt
    if t[0] < 0:
        raise ScenarioError(f"{label} line 2, column t", t[0], "a time >= 0 (s)")
    holds = np.diff(t) / dt
    steps = np.rint(holds)
    for i, (h, n) in enumerate(zip(holds, steps)):
        if not n >= 1 or abs(h - n) > 1e-6 * max(1.0, n):
            raise ScenarioError(
                f"{label} line {i + 3}, column t",
                float(t[i + 1]),
                f"later than the previous row ({t[i]}) by a whole number of simulation.dt = {dt}",
            )
    # the Python loop's work, refused before it starts (a last time of 1e5 s would be 1e8 periods, hours)
    OPENLOOP_STEPS.check(int(steps.sum()), label, str(path), f"sampling periods of simulation.dt = {dt} s in all")
    return Inputs(t=t, u=data[:, 1:], steps=np.append(steps, 0).astype(np.int64))


def trajectory_row(scenario, t, state) -> tuple:
    """(t, x, y, z, phi, theta, psi, u, v, w, p, q, r) from a plant state."""
    if state.full:
        s = state.full
        return (t,) + tuple(s[:12])
    x, y, z, theta, psi = state.eta
    u, v, w, q, r = state.nu
    p = -r * math.tan(theta) if scenario.vehicle_model == "roll-constrained" else 0.0
    return (t, x, y, z, 0.0, theta, psi, u, v, w, p, q, r)


@dataclass
class OpenLoopResult:
    trajectory: np.ndarray
    failure: dict | None
    plant: str

    @property
    def completed(self) -> bool:
        return self.failure is None


def run_openloop(scenario, inputs: Inputs, plant=None) -> OpenLoopResult:
    """Drive the scenario's plant with ``inputs``; never raises
    :class:`SimulationFailure` (it is in ``failure``, with the rows done)."""
    from ..engine.simulation import make_plant

    plant = plant if plant is not None else make_plant(scenario)
    remus = scenario.vehicle_model == "remus100"
    limits = scenario.actuators.limits
    uncertainty = UncertaintyStream(scenario.uncertainty.mode, scenario.uncertainty.delta, scenario.simulation.seed)
    dt = scenario.simulation.dt
    t0 = float(inputs.t[0])
    state = plant.reset(scenario.initial.eta, scenario.initial.nu, t0)
    out = np.empty((inputs.t.size, len(TRAJECTORY_COLUMNS)))
    failure = None
    k = 0
    done = 0
    try:
        for i in range(inputs.t.size):
            out[i] = trajectory_row(scenario, float(inputs.t[i]), state)
            done = i + 1
            a, b, c = inputs.u[i].tolist()
            if remus:
                cmd = (a, b, c)
            else:
                cmd = tuple(min(max(x, -lim), lim) for x, lim in zip((a, b, c), limits))
            for _ in range(int(inputs.steps[i])):
                state = plant.advance(cmd, uncertainty.draw(k))
                k += 1
    except SimulationFailure as err:
        failure = {"time": t0 + k * dt, "channel": err.channel, "reason": err.reason}
    except (ArithmeticError, ValueError) as err:
        failure = {"time": t0 + k * dt, "channel": "plant", "reason": f"{type(err).__name__}: {err}"}
    finally:
        plant.close()
    return OpenLoopResult(trajectory=out[:done], failure=failure, plant=type(plant).__name__)


def write_csv_atomic(path: Path, columns, rows) -> None:
    """``rows`` to ``path`` through a temporary file in the same folder, renamed (:func:`atomic.replacing`:
    on any error the temporary file is removed and an earlier ``path`` is left as it was)."""
    with replacing(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as f:
        f.write(",".join(columns) + "\n")
        for row in rows:
            f.write(",".join(repr(float(x)) for x in row) + "\n")
