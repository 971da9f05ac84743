"""Steps per second of the Gymnasium environments (prints figures; not a test).

    .venv/bin/python benchmarks/bench_gym.py                     # N = 256 (the issue's target)
    .venv/bin/python benchmarks/bench_gym.py --num-envs 64 256 1024 --steps 2000
    .venv/bin/python benchmarks/bench_gym.py --num-envs 8 32 --frame-skip 50 --steps 200   # train_ppo's setting

For the vector environment (``make_vec(..., vectorization_mode=
"vector_entry_point")``): env-steps per second = num_envs x steps / time, with
zero actions on the default scenario from Monte-Carlo starts, both per wall
second and per CPU second of this process (``time.process_time``: less
sensitive to other jobs on a shared machine).  For the single environments:
steps per second with zero actions.  Target (issue 14): >= 500,000 env-steps/s
at N = 256.  With ``--frame-skip F`` a step is F sampling periods, and the
table counts env-steps (F periods each) and periods per second.  The
machine's load is printed first.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np

import auv_mujoco  # noqa: F401


def measure(step, steps):
    step()  # warm
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        step()
    return time.perf_counter() - w0, time.process_time() - c0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num-envs", type=int, nargs="+", default=[256])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--single-steps", type=int, default=2000)
    ap.add_argument("--frame-skip", type=int, default=1, help="sampling periods per step (default 1)")
    args = ap.parse_args(argv)
    print(f"load: {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min) on {os.cpu_count()} CPUs")
    F = args.frame_skip
    print(f"\nframe_skip = {F}")
    print(
        "\n| environment | num_envs | env-steps/s (wall) | env-steps/s (CPU) | periods/s (CPU) | us per step call (wall) |"
    )
    print("|---|---|---|---|---|---|")
    for n in args.num_envs:
        env = gym.make_vec("auv_mujoco/Tracking-v0", num_envs=n, vectorization_mode="vector_entry_point", frame_skip=F)
        env.reset(seed=0)
        zeros = np.zeros((n, 3))
        wall, cpu = measure(lambda env=env, zeros=zeros: env.step(zeros), args.steps)
        print(
            f"| TrackingVectorEnv | {n} | {n * args.steps / wall:,.0f} | {n * args.steps / cpu:,.0f} "
            f"| {F * n * args.steps / cpu:,.0f} | {1e6 * wall / args.steps:,.0f} |"
        )
    for env_id in ("auv_mujoco/Tracking-v0", "auv_mujoco/TrackingMuJoCo-v0"):
        env = gym.make(env_id, record=False, frame_skip=F)
        env.reset(seed=0)
        zeros = np.zeros(3)
        wall, cpu = measure(lambda env=env, zeros=zeros: env.step(zeros), args.single_steps)
        print(
            f"| {env_id} | 1 | {args.single_steps / wall:,.0f} | {args.single_steps / cpu:,.0f} "
            f"| {F * args.single_steps / cpu:,.0f} | {1e6 * wall / args.single_steps:,.0f} |"
        )


if __name__ == "__main__":
    main()
