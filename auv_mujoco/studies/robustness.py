"""Robustness study (issue 13): the paper's controller on the paper's vehicle and on REMUS 100,
crossed with currents, sensor noise and actuator lags, Monte-Carlo over starts.

Grid: vehicle {paper (models/paper.toml), remus100 (models/remus100-tracking.toml)} x current
{none, 0.3 m/s constant toward east, 0.6 m/s Gauss-Markov toward east} x noise {off, on} x actuators
{ideal, lagged}.  At each point ``starts`` runs from the scenario's initial position moved by a
uniform draw in a ball of ``start_radius`` m and its heading by U[-0.3, 0.3] rad (seeded by the run
index, the same starts at every point).

Per run: success = the run completed and its mean distance to p_h over the last half of the run
is below ``success_distance``; the mean distance over that half; the mean |controlled errors|
(rho, theta, phi) after T_c; transmissions saved (mean over u, q, r); actuator effort = RMS of the
applied (tau_u, tau_q, tau_r) over actuators.limits, averaged over the channels; the saturated
fraction.  Failed runs count as failures and enter the averages only through the success rate.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field

import numpy as np

from ..base.tables import markdown_table
from ..engine.metrics import summarize

VEHICLES = {"paper": "paper", "remus100": "remus100-tracking"}
CURRENTS: dict[str, list] = {
    "none": [("current.speed", 0.0)],
    "0.3 const": [("current.speed", 0.3), ("current.direction", math.pi / 2)],
    "0.6 GM": [
        ("current.speed", 0.6),
        ("current.direction", math.pi / 2),
        ("current.variation", "gauss-markov"),
        ("current.mu", 0.1),
        ("current.sigma", 0.1),
    ],
}
# position 0.1 m (INS/DVL), depth 0.05 m, attitude 0.005 rad, velocities 0.02 m/s, rates 0.005 rad/s
NOISE: dict[str, list] = {
    "off": [],
    "on": [
        ("sensors.eta_noise", [0.1, 0.1, 0.05, 0.005, 0.005]),
        ("sensors.nu_noise", [0.02, 0.02, 0.02, 0.005, 0.005]),
    ],
}
ACTUATORS: dict[str, list] = {
    "ideal": [("actuators.dynamics", "ideal")],
    # REMUS: PythonVehicleSimulator's T_delta = 0.1 s, T_n = 1 s; paper vehicle: 0.1 s on every torque
    "lagged": [("actuators.dynamics", "lagged"), ("actuators.torque_time_constant", 0.1)],
}


@dataclass(frozen=True)
class StudySettings:
    starts: int = 4
    start_radius: float = 2.0
    success_distance: float = 1.0
    vehicles: tuple = tuple(VEHICLES)
    duration: dict = field(default_factory=dict)  # per vehicle, s (default: the scenario's)


@dataclass
class PointResult:
    vehicle: str
    current: str
    noise: str
    actuators: str
    runs: list  # per-run dicts

    def row(self) -> dict:
        ok = [r for r in self.runs if r["completed"]]

        def mean(key):
            vals = [r[key] for r in ok if r[key] is not None]
            return float(np.mean(vals)) if vals else None

        failures = sorted({r["failure"] for r in self.runs if r["failure"]})
        return {
            "vehicle": self.vehicle,
            "current": self.current,
            "noise": self.noise,
            "actuators": self.actuators,
            "runs": len(self.runs),
            "success": sum(r["success"] for r in self.runs) / len(self.runs),
            "distance": mean("distance"),
            "err_rho": mean("err_rho"),
            "err_theta": mean("err_theta"),
            "err_phi": mean("err_phi"),
            "saved": mean("saved"),
            "effort": mean("effort"),
            "saturated": mean("saturated"),
            "failures": "; ".join(failures),
        }


def start_overrides(scenario, k, radius):
    """The k-th start: the scenario's initial position + a uniform point in a ball, heading +- 0.3 rad."""
    rng = np.random.default_rng([k, 0x57A7])
    d = rng.normal(size=3)
    d *= radius * rng.uniform() ** (1 / 3) / np.linalg.norm(d)
    eta = list(scenario.initial.eta)
    eta[0] += d[0]
    eta[1] += d[1]
    eta[2] += d[2]
    eta[4] += rng.uniform(-0.3, 0.3)
    return [("initial.eta", eta), ("simulation.seed", k)]


def run_metrics(results, success_distance) -> dict:
    t = results.time
    d = np.linalg.norm(results["eta"][:, :3] - results["reference"], axis=1)
    s = summarize(results)
    duration = float(results.scenario["simulation"]["duration"])
    failure = None
    if not results.completed:
        f = results.failure
        failure = f"{f['channel']}: {f['reason'].split(':')[0]}"
    half = t >= 0.5 * duration
    distance = float(d[half].mean()) if results.completed and half.any() else None
    limits = np.array(results.scenario["actuators"]["limits"])
    effort = float(np.mean(np.sqrt(np.mean(results["applied"] ** 2, axis=0)) / limits))
    err = s["mean_abs_error"]
    saved = [v for v in s["saved"].values() if v is not None]
    return {
        "completed": results.completed,
        "failure": failure,
        "success": bool(results.completed and distance is not None and distance < success_distance),
        "distance": distance,
        "err_rho": err["rho"],
        "err_theta": err["theta"],
        "err_phi": err["phi"],
        "saved": float(np.mean(saved)) if saved else None,
        "effort": effort,
        "saturated": float(np.mean(results["saturated"])),
    }


def run_study(settings: StudySettings, progress=None):
    from ..engine.simulation import simulate
    from ..schema.scenario import controller_alone, load_scenario

    points = []
    grid = [(v, c, n, a) for v in settings.vehicles for c in CURRENTS for n in NOISE for a in ACTUATORS]
    for i, (v, c, n, a) in enumerate(grid):
        # the controller alone in every cell: auto flies the capture only in calm, noise-free water
        base = controller_alone(load_scenario(VEHICLES[v], CURRENTS[c] + NOISE[n] + ACTUATORS[a]))
        if v in settings.duration:
            base = base.with_overrides([("simulation.duration", settings.duration[v])])
        runs = []
        for k in range(settings.starts):
            sc = base.with_overrides(start_overrides(base, k, settings.start_radius))
            runs.append(run_metrics(simulate(sc), settings.success_distance))
        points.append(PointResult(v, c, n, a, runs))
        if progress is not None:
            progress(i + 1, len(grid))
    return points


COLUMNS = (
    "vehicle",
    "current",
    "noise",
    "actuators",
    "runs",
    "success",
    "distance",
    "err_rho",
    "err_theta",
    "err_phi",
    "saved",
    "effort",
    "saturated",
    "failures",
)


def table_markdown(points) -> str:
    def f(x, spec):
        return "-" if x is None else format(x, spec)

    header = [
        "vehicle",
        "current",
        "noise",
        "actuators",
        "success",
        "distance (m)",
        "mean abs error rho (m) / theta / phi (rad)",
        "saved",
        "effort",
        "saturated",
        "failures",
    ]
    cells = []
    for p in points:
        r = p.row()
        cells.append(
            [
                r["vehicle"],
                r["current"],
                r["noise"],
                r["actuators"],
                f"{r['success']:.0%} ({r['runs']})",
                f(r["distance"], ".3f"),
                f"{f(r['err_rho'], '.3f')} / {f(r['err_theta'], '.3f')} / {f(r['err_phi'], '.3f')}",
                f(r["saved"], ".1%"),
                f(r["effort"], ".2f"),
                f(r["saturated"], ".0%"),
                r["failures"] or "-",
            ]
        )
    return "\n".join(markdown_table(header, cells))


def write_csv(points, path):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for p in points:
            w.writerow(p.row())


def figure(points, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [p.row() for p in points]
    labels = [f"{r['current']}\n{r['noise']}/{r['actuators']}" for r in rows if r["vehicle"] == rows[0]["vehicle"]]
    vehicles = list(dict.fromkeys(r["vehicle"] for r in rows))
    metrics = (
        ("success", "success rate", None),
        ("distance", "distance to p_h, last half (m)", "log"),
        ("saved", "transmissions saved", None),
        ("effort", "actuator effort (RMS / limit)", None),
    )
    fig, axes = plt.subplots(len(metrics), 1, figsize=(12, 2.6 * len(metrics)), sharex=True)
    x = np.arange(len(labels))
    width = 0.8 / len(vehicles)
    for ax, (key, title, scale) in zip(axes, metrics):
        for j, v in enumerate(vehicles):
            vals = [r[key] if r[key] is not None else np.nan for r in rows if r["vehicle"] == v]
            ax.bar(x + (j - (len(vehicles) - 1) / 2) * width, vals, width, label=v)
        ax.set_ylabel(title, fontsize=8)
        if scale:
            ax.set_yscale(scale)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xticks(x)
    axes[-1].set_xticklabels(labels, fontsize=7)
    fig.suptitle("The paper's controller: paper vehicle and REMUS 100 under current, noise and actuator lag")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
