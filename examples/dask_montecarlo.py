"""A Monte-Carlo study on a dask cluster, checked against the local process pool.

    .venv/bin/python examples/dask_montecarlo.py                      # a LocalCluster of 2 workers
    .venv/bin/python examples/dask_montecarlo.py --address tcp://A:8786   # a running scheduler

Needs the [dask] extra (pip install "auv-mujoco[dask]").  The same as
``auv-track montecarlo --executor dask``, from Python: the study is cut into
chunks (``montecarlo.run_chunk``, plain data in and out) and each chunk runs
on a dask worker.  The results do not depend on where a chunk ran, which
the last line checks.
"""

from __future__ import annotations

import argparse

from auv_mujoco.io.executors import open_executor
from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import montecarlo


def comparable(summaries):
    return [{k: v for k, v in s.items() if k != "wall_time_s"} for s in summaries]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--address", default=None, help="a dask scheduler (default: start a LocalCluster)")
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--duration", type=float, default=2.0, help="simulated seconds per run")
    args = ap.parse_args(argv)

    scenario = load_scenario("paper-random", [f"simulation.duration={args.duration}"])
    spec = "dask" if args.address is None else f"dask={args.address}"
    with open_executor(spec, workers=2) as executor:
        study = montecarlo.run_montecarlo(scenario, args.runs, seed=1, executor=executor, chunk_size=2)
    stats = montecarlo.statistics(montecarlo.rows(study.runs, study.summaries))
    d = stats["metrics"]["distance_to_reference.mean"]
    print(
        f"{stats['runs']} runs of {args.duration:g} s on {spec}: {stats['completed']} completed; "
        f"mean distance to p_h {d['mean']:.4f} m (p5 {d['p5']:.4f}, p95 {d['p95']:.4f})"
    )
    local = montecarlo.run_montecarlo(scenario, args.runs, seed=1, workers=2, chunk_size=2)
    same = comparable(local.summaries) == comparable(study.summaries)
    print(f"identical to the local process pool: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
