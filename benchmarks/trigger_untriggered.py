"""The paper's event trigger against the untriggered controller on the same envelope starts (docs/triggers.md).

docs/triggers.md's sweep prices each trigger by its ITAE over the untriggered run's, and docs/tune.md's
"Table 6: the triggers tuned alike" reports the paper trigger's absolute ITAE on 200 held-out starts. This
puts the untriggered controller (``trigger.name = "periodic"``, ``every = 1``: it transmits every sample)
beside the scenario's own trigger on those starts: montecarlo's default draws (position +- 2 m, pitch +- 0.1
rad, yaw +- 0.5 rad, the disturbance phase), draw indices --first ... --first + --starts - 1 (tune.md's
held-out starts are 50 ... 249), --duration s each. ``--capture off`` runs the controller alone, as the
trigger sweep and the tunes do (the planned capture in front of it flies p_h without the trigger);
``--capture auto`` is the scenario's default (the capture, then the controller).

Per trigger: runs, stops, saved (1 - transmissions / samples, the mean over u, q, r), ITAE (the tune's
metric: summed over rho, theta, phi) and per error, the mean distance to p_h over the run and after T_c.

    nice -n 10 .venv/bin/python benchmarks/trigger_untriggered.py [--scenario paper] [--starts 200] [--first 50]
        [--duration 20] [--capture off|auto]
"""

from __future__ import annotations

import argparse

import numpy as np

from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import montecarlo as mc
from auv_mujoco.studies.tune import _metric

TRIGGERS = {
    "the scenario's (paper (48)-(51), Table 3)": [],
    "untriggered (periodic, every 1)": [("trigger.name", "periodic"), ("trigger.every", 1)],
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--starts", type=int, default=200)
    ap.add_argument("--first", type=int, default=50, help="the first draw index (tune.md's held-out: 50)")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--capture", default="off", choices=("off", "auto"))
    args = ap.parse_args()
    print(
        f"scenario {args.scenario}, capture {args.capture}, draws {mc.DrawRanges()}, indices {args.first}-"
        f"{args.first + args.starts - 1}, {args.duration:g} s"
    )
    print("| trigger | runs | stops | saved | ITAE | ITAE rho / theta / phi | distance (m) | after T_c (m) |")
    print("|---|---|---|---|---|---|---|---|")
    for name, overrides in TRIGGERS.items():
        sc = load_scenario(
            args.scenario,
            [("capture.mode", args.capture), ("simulation.duration", args.duration)] + overrides,
        )
        runs = mc.draw_runs(sc, args.starts, mc.DrawRanges(), sc.simulation.seed, start=args.first)
        summaries = [s for t in mc.make_tasks(sc, runs, 50, None) for s in mc.run_chunk(t)["summaries"]]
        done = [s for s in summaries if s["completed"]]

        def mean(metric, done=done):
            return float(np.mean([_metric(s, metric) for s in done]))

        print(
            f"| {name} | {len(summaries)} | {len(summaries) - len(done)} | {1 - mean('transmissions'):.2%} | "
            f"{mean('itae'):.4g} | {mean('itae.rho'):.4g} / {mean('itae.theta'):.4g} / {mean('itae.phi'):.4g} | "
            f"{mean('distance'):.4g} | {mean('distance.mean_after_tc'):.4g} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
