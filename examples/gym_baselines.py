"""Train-free baselines on the Gymnasium environment: the paper's controller and a PD law.

    .venv/bin/python examples/gym_baselines.py                  # 40 s, the default scenario
    .venv/bin/python examples/gym_baselines.py --duration 10 --seed 3   # a Monte-Carlo start

Each policy drives ``auv_mujoco/Tracking-v0`` for one episode; the script
prints the return and what it is made of (the reward's terms, summed the way
``docs/gymnasium.md`` defines them), the mean distance to p_h and the
transmissions per channel.  A learned policy is compared with these on the
same scenario and start (``--seed``; without it, the scenario's own start).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import auv_mujoco  # noqa: F401  (registers the environments)
from auv_mujoco.envs.policies import PaperPolicy, PDPolicy


def episode(env, policy, seed):
    options = {"nominal": True} if seed is None else None
    obs, info = env.reset(seed=seed if seed is not None else 0, options=options)
    base = env.unwrapped
    rp, dt = base.reward_params, base.dt
    total = distance = effort = 0.0
    transmissions = np.zeros(3, int)
    steps = 0
    previous = None
    while True:
        action = policy(obs, info)
        a = np.clip(np.asarray(action, float), -1.0, 1.0)
        transmissions += np.ones(3, int) if previous is None else (a != previous)
        previous = a
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        distance += dt * np.linalg.norm(obs[11:14])
        effort += dt * float(a @ a)
        steps += 1
        if terminated or truncated:
            break
    return {
        "return": total,
        "distance_integral": distance,
        "effort_integral": effort,
        "transmissions": transmissions,
        "steps": steps,
        "failure": info["failure"],
        "distance_term": -rp.distance * distance,
        "effort_term": -rp.effort * effort,
        "transmission_term": -rp.transmission * int(transmissions.sum()),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=None, help="scenario TOML or embedded name (default: paper)")
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    ap.add_argument("--seed", type=int, default=None, help="a Monte-Carlo start of this study seed")
    args = ap.parse_args(argv)
    overrides = {} if args.duration is None else {"simulation.duration": args.duration}
    env = gym.make("auv_mujoco/Tracking-v0", scenario=args.scenario, overrides=overrides)
    print(
        f"{'policy':8s} {'return':>9s} {'distance':>9s} {'effort':>8s} {'transmit':>9s} "
        f"{'mean |p-p_h| (m)':>17s} {'transmissions u/q/r':>20s}  end"
    )
    for name, policy in (("paper", PaperPolicy(env)), ("PD", PDPolicy(env))):
        r = episode(env, policy, args.seed)
        seconds = r["steps"] * env.unwrapped.dt
        end = "truncated" if r["failure"] is None else f"failed: {r['failure']['reason']}"
        print(
            f"{name:8s} {r['return']:9.3f} {r['distance_term']:9.3f} {r['effort_term']:8.3f} "
            f"{r['transmission_term']:9.3f} {r['distance_integral'] / seconds:17.4f} "
            f"{'/'.join(str(int(x)) for x in r['transmissions']):>20s}  {end} at {seconds:g} s"
        )


if __name__ == "__main__":
    main()
