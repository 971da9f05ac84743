"""Write docs/robustness.md from today's runs: the REMUS 100 tracking run on both plants and the
robustness table of `auv-track robustness --out renders/robustness` (run that first; docs/regenerate.sh does).

    python3 docs/robustness_doc.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from auv_mujoco.base.tables import markdown_table
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def tracking_rows():
    cells = []
    for plant in ("ode", "mujoco"):
        r = simulate(load_scenario("remus100-tracking", [("plant.name", plant)]))
        s = r.summary()
        d, e, sv, sat = s["distance_to_reference"], s["mean_abs_error"], s["saved"], s["saturated_fraction"]
        roll = float(np.abs(r["roll"][:, 0]).max())
        cells.append(
            [
                plant,
                r.completed,
                f"{d['mean_after_tc']:.3f} / {d['max_after_tc']:.3f}",
                f"{e['rho']:.3f} / {e['theta']:.4f} / {e['phi']:.4f}",
                " / ".join(f"{sv[c]:.1%}" for c in "uqr"),
                " / ".join(f"{sat[c]:.0%}" for c in "uqr"),
                f"{roll:.4f}",
            ]
        )
    header = [
        "plant",
        "completed",
        "distance to p_h, mean / max after T_c (m)",
        "mean abs error rho (m) / theta / phi (rad)",
        "transmissions saved u / q / r",
        "saturated u / q / r",
        "max abs roll (rad)",
    ]
    return "\n".join(markdown_table(header, cells))


def current_diagnosis(name):
    """Why REMUS loses the helix in a current: 20 s windows of one run (the scenario's own start, ideal actuators)."""
    from auv_mujoco.studies.robustness import ACTUATORS, CURRENTS

    sc = load_scenario("remus100-tracking", CURRENTS[name] + ACTUATORS["ideal"])
    r = simulate(sc)
    t, eta, nu = r.time, r["eta"], r["nu"]
    d = np.linalg.norm(eta[:, :3] - r["reference"], axis=1)
    V, beta = sc.current.speed, sc.current.direction
    # water-relative surge speed (level attitude): u - V cos(beta - psi); the GM deviation is left out
    u_r = nu[:, 0] - V * np.cos(beta - eta[:, 4])
    rows = [
        f"**{name}** ({'completed' if r.completed else 'failed'}):",
        "",
    ]
    cells = []
    for lo in range(0, int(sc.simulation.duration), 20):
        m = (t >= lo) & (t < lo + 20)
        sat = r["saturated"][m].mean(axis=0)
        cells.append(
            [
                f"{lo}-{lo + 20}",
                f"{d[m].mean():.2f}",
                f"{nu[m, 0].mean():.2f}",
                f"{u_r[m].mean():.2f} / {u_r[m].min():.2f}",
                f"{(u_r[m].mean() / 1.5) ** 2:.0%}",
                " / ".join(f"{x:.0%}" for x in sat),
                f"{r['actuator_actual'][m, 2].mean():.0f}",
                f"{np.abs(r['los'][m, 2]).mean():.2f}",
            ]
        )
    header = [
        "window (s)",
        "distance to p_h (m)",
        "ground speed u (m/s)",
        "water speed u_r, mean / min (m/s)",
        "fin authority (u_r / 1.5)^2",
        "saturated u / q / r",
        "propeller (rpm)",
        "abs LOS yaw error (rad)",
    ]
    return "\n".join(rows + markdown_table(header, cells))


def allocation_comparison():
    """The allocation at the measured (ground) speed against the water-relative one, one run per current."""
    from auv_mujoco.studies.robustness import ACTUATORS, CURRENTS

    cells = []
    for name in ("0.3 const", "0.6 GM"):
        for speed in ("measured", "water"):
            sc = load_scenario(
                "remus100-tracking", CURRENTS[name] + ACTUATORS["ideal"] + [("actuators.allocation_speed", speed)]
            )
            r = simulate(sc)
            d = np.linalg.norm(r["eta"][:, :3] - r["reference"], axis=1)[r.time >= 0.5 * sc.simulation.duration]
            cells.append([name, speed, r.completed, f"{d.mean():.2f} / {d.max():.2f}"])
    header = ["current", "allocation_speed", "completed", "distance to p_h, last half: mean / max (m)"]
    return "\n".join(markdown_table(header, cells))


def helix_radius_rows():
    """The tracking scenario on helices of other radii at the same 1.5 m/s."""
    cells = []
    for radius in (30.0, 20.0, 10.0):
        w = 1.5 / radius
        sc = load_scenario(
            "remus100-tracking",
            [
                ("reference.x.terms", [[radius, w, 0.0]]),
                ("reference.y.terms", [[radius, w, 1.5707963267948966]]),
                ("reference.y.offset", -radius),
            ],
        )
        r = simulate(sc)
        d = np.linalg.norm(r["eta"][:, :3] - r["reference"], axis=1)[r.time >= 0.5 * sc.simulation.duration]
        cells.append(
            [
                f"{radius:.0f}",
                f"{w:.3f}",
                r.completed,
                f"{d.mean():.2f} / {d.max():.2f}",
                f"{r['saturated'][:, 2].mean():.0%}",
            ]
        )
    header = [
        "helix radius (m)",
        "yaw rate (rad/s)",
        "completed",
        "distance to p_h, last half: mean / max (m)",
        "rudder saturated",
    ]
    return "\n".join(markdown_table(header, cells))


def main():
    table = (ROOT / "renders" / "robustness" / "robustness.md").read_text().strip()
    text = f"""# REMUS 100 with the paper's controller: generated results

Generated by `python3 docs/robustness_doc.py` (after `auv-track robustness --out renders/robustness`); every number
below comes from those runs. Prose and method: [remus100.md](remus100.md).

## The tracking scenario (`models/remus100-tracking.toml`), both plants

{tracking_rows()}

## Helix radius (the same scenario, 1.5 m/s)

{helix_radius_rows()}

## Robustness (`auv-track robustness --starts 3 --duration paper=20`: 3 starts per point, the paper vehicle over 20 s, REMUS over its 120 s)

![robustness](../renders/robustness/robustness.png)

{table}

## Why REMUS loses the helix in a current

The current flows toward east across the helix. 20-second windows of one run per current (the scenario's own
start, ideal actuators):

{current_diagnosis("0.3 const")}

{current_diagnosis("0.6 GM")}

Inverting the fin maps at the water-relative speed (`actuators.allocation_speed = "water"`, as a DVL in
water-track mode would measure it) instead of the measured ground speed:

{allocation_comparison()}
"""
    (ROOT / "docs" / "robustness.md").write_text(text)
    print("wrote docs/robustness.md")


if __name__ == "__main__":
    main()
