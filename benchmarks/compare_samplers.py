"""Which optuna sampler ``auv-track tune`` uses by default: CMA-ES, TPE and random search on one problem.

The problem is a real tune: the paper scenario's ell, zeta, upsilon, lambda_z2 and T_c (5 keys) against
distance + 0.01 ITAE (mean over 10 starts of 10 s).  Each sampler runs the same budget on three seeds (the
seed draws the starts and seeds the sampler: per seed, every sampler sees the same starts); printed: the best value after 16, 32 and 64 trials, per seed and the
mean.  The winner is the default of ``--sampler auto`` for a weighted objective (docs/tune.md).

    nice -n 10 .venv/bin/python benchmarks/compare_samplers.py [--trials 64] [--workers 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import montecarlo as mc
from auv_mujoco.studies import tune

SPACE = {
    "controller.ell": {"low": 0.5, "high": 4.0},
    "controller.zeta": {"low": 0.3, "high": 3.0, "scale": "log"},
    "controller.upsilon": {"low": 0.3, "high": 3.0, "scale": "log"},
    "controller.lambda_z2": {"low": 0.3, "high": 3.0, "scale": "log"},
    "controller.Tc": {"low": 2.0, "high": 8.0},
}
OBJECTIVE = {"weights": {"distance": 1.0, "itae": 0.01}}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=64)
    ap.add_argument("--starts", type=int, default=10)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    scenario = load_scenario("paper", [("simulation.duration", args.duration)])
    dims = tune.parse_space(SPACE, scenario)
    objective = tune.parse_objective(OBJECTIVE)
    checkpoints = [c for c in (16, 32, 64, 128) if c <= args.trials]
    table = {}
    with ProcessPoolExecutor(args.workers) as pool, tempfile.TemporaryDirectory() as tmp:
        for sampler in ("cmaes", "tpe", "random"):
            for seed in range(args.seeds):
                config = tune.TuneConfig(
                    scenario=scenario.to_dict(),
                    dims=dims,
                    objective=objective,
                    ranges=mc.DrawRanges(),
                    n_starts=args.starts,
                    seed=seed,
                    sampler=sampler,
                    source=scenario.source,
                )
                url = f"sqlite:///{Path(tmp) / f'{sampler}-{seed}.db'}"
                start = time.process_time()
                result = tune.run_tune(config, args.trials, url, executor=pool)
                values = [t.values[0] for t in sorted(tune.complete_trials(result.study), key=lambda t: t.number)]
                best = np.minimum.accumulate(values)
                table[(sampler, seed)] = [float(best[c - 1]) for c in checkpoints]
                print(
                    f"{sampler:7s} seed {seed}: best after {checkpoints} trials = "
                    + ", ".join(f"{v:.4f}" for v in table[(sampler, seed)])
                    + f"  ({time.process_time() - start:.1f} s CPU here)",
                    flush=True,
                )
    print("\nmean best over the seeds (lower is better):")
    for sampler in ("cmaes", "tpe", "random"):
        rows = np.array([table[(sampler, s)] for s in range(args.seeds)])
        print(f"{sampler:7s} " + "  ".join(f"{c} trials: {v:.4f}" for c, v in zip(checkpoints, rows.mean(axis=0))))


if __name__ == "__main__":
    main()
