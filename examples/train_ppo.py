"""Train stable-baselines3's PPO on the tracking task, then compare it with the baselines.

    pip install 'auv-mujoco[rl]'        # stable-baselines3 (and torch)
    .venv/bin/python examples/train_ppo.py --minutes 10 --out runs/ppo
    .venv/bin/python examples/train_ppo.py --timesteps 20000 --eval-runs 4   # a quick look

Training: ``auv_mujoco.envs.sb3.SB3VecEnv`` (N analytic runs a step in
compiled loops) with ``frame_skip`` sampling periods a step (50 x 1 ms: the
agent acts at 20 Hz; one step a sampling period makes 40,000-step episodes
that PPO cannot credit), float32 spaces, Monte-Carlo starts of the studies
``--seed`` + j, and SB3's ``VecNormalize`` (running means of the
observation and the reward: the 17 observations span metres, radians and
m/s).  It stops at ``--timesteps`` or after ``--minutes`` of wall time,
whichever comes first.

Evaluation: ``--eval-runs`` starts of a study no training run drew from
(``--eval-seed``), each for one episode, by the trained policy
(deterministic), uniform random actions, zero action and the paper's
controller (``PaperPolicy``, at the paper's own sampling period).  It
prints each policy's mean and worst return and how many episodes ended at
the pitch limit (Assumption 4) or another failure.  Returns are integrals
over time (``docs/gymnasium.md``), so a 20 Hz policy and the 1 kHz paper
controller are on one scale; only the transmission term counts events.

``--out DIR`` saves the model (``ppo.zip``) and the normalisation
(``vecnormalize.pkl``) there.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import auv_mujoco  # noqa: F401  (registers the environments)
from auv_mujoco.envs.policies import PaperPolicy

FRAME_SKIP = 50  # 50 ms control period: 800 steps per 40 s episode
PPO_PARAMS = {  # SB3's defaults but for a rollout of 32 envs x 64 steps and a smaller initial action spread
    "n_steps": 64,
    "batch_size": 256,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "learning_rate": 3e-4,
    "ent_coef": 0.0,
    "policy_kwargs": {"log_std_init": -1.0},
}


def make_train_env(args):
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from auv_mujoco.envs.sb3 import SB3VecEnv

    venv = SB3VecEnv(
        args.num_envs,
        scenario=args.scenario,
        overrides=overrides(args),
        frame_skip=args.frame_skip,
        dtype="float32",
    )
    venv.seed(args.seed)  # sub-environment j: the study of seed args.seed + j
    return VecNormalize(VecMonitor(venv), norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=PPO_PARAMS["gamma"])


def overrides(args):
    return {} if args.duration is None else {"simulation.duration": args.duration}


def train(args):
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)  # the env is the batch; a second torch thread competes with it on 2 cores

    class WallClock(BaseCallback):
        def __init__(self, seconds):
            super().__init__()
            self.deadline = time.perf_counter() + seconds

        def _on_step(self):
            return time.perf_counter() < self.deadline

    venv = make_train_env(args)
    model = PPO("MlpPolicy", venv, seed=args.seed, verbose=0, device="cpu", **PPO_PARAMS)
    start, cpu = time.perf_counter(), time.process_time()
    model.learn(args.timesteps, callback=WallClock(60.0 * args.minutes))
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    print(
        f"trained {model.num_timesteps:,} steps ({model.num_timesteps * args.frame_skip:,} sampling periods) "
        f"in {wall:.0f} s wall, {cpu:.0f} s CPU: {model.num_timesteps / wall:,.0f} steps/s"
    )
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        model.save(out / "ppo.zip")
        venv.save(str(out / "vecnormalize.pkl"))
    return model, venv


def evaluate(env, act, runs, seed):
    """Returns and endings of ``runs`` episodes of the study ``seed`` under ``act(obs, info)``."""
    returns, endings = [], []
    for i in range(runs):
        obs, info = env.reset(seed=seed) if i == 0 else env.reset()
        total = 0.0
        while True:
            obs, reward, terminated, truncated, info = env.step(act(obs, info))
            total += reward
            if terminated or truncated:
                break
        failure = info["failure"]
        endings.append("ok" if failure is None else ("pitch" if "pitch" in failure["reason"] else failure["channel"]))
        returns.append(total)
    return np.array(returns), endings


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=None, help="scenario TOML or embedded name (default: paper)")
    ap.add_argument(
        "--duration", type=float, default=None, help="simulated seconds an episode (default: the scenario's)"
    )
    ap.add_argument("--timesteps", type=int, default=2_000_000, help="PPO's budget in env steps")
    ap.add_argument("--minutes", type=float, default=10.0, help="stop training after this much wall time")
    # 32: the vector env's step has a fixed cost of Python around its compiled loops; at 32 sub-environments it
    # gives ~3x the env-steps per CPU second of 8 (7,500 against 2,400 at frame_skip 50, measured under load)
    ap.add_argument("--num-envs", type=int, default=32)
    ap.add_argument("--frame-skip", type=int, default=FRAME_SKIP)
    ap.add_argument("--seed", type=int, default=0, help="training studies: seeds SEED ... SEED + num_envs - 1")
    ap.add_argument("--eval-seed", type=int, default=10_000, help="the held-out study of the evaluation starts")
    ap.add_argument("--eval-runs", type=int, default=20)
    ap.add_argument("--out", default=None, help="save ppo.zip and vecnormalize.pkl here")
    ap.add_argument("--json", action="store_true", help="print the results as one JSON line too")
    args = ap.parse_args(argv)
    if args.eval_seed in range(args.seed, args.seed + args.num_envs):
        ap.error("--eval-seed must differ from the training studies' seeds (--seed ... --seed + num_envs - 1)")

    model, venv = train(args)
    venv.training = False  # evaluation reads the running means, never updates them

    def make(frame_skip, dtype):
        return gym.make(
            "auv_mujoco/Tracking-v0",
            scenario=args.scenario,
            overrides=overrides(args),
            frame_skip=frame_skip,
            dtype=dtype,
            max_episode_steps=10**9,  # no TimeLimit before the env's own truncation at simulation.duration
            record=False,
        )

    rng = np.random.default_rng(args.eval_seed)
    learned_env = make(args.frame_skip, "float32")
    paper_env = make(1, "float64")
    paper = PaperPolicy(paper_env)
    policies = {
        "PPO": (learned_env, lambda obs, info: model.predict(venv.normalize_obs(obs), deterministic=True)[0]),
        "random": (learned_env, lambda obs, info: rng.uniform(-1.0, 1.0, 3).astype(np.float32)),
        "zero": (learned_env, lambda obs, info: np.zeros(3, np.float32)),
        "paper": (paper_env, paper),
    }
    print(f"\n{args.eval_runs} held-out starts (study seed {args.eval_seed}):")
    print(f"{'policy':8s} {'mean return':>12s} {'worst':>10s} {'pitch limit':>12s} {'other failures':>15s}")
    table = {}
    for name, (env, act) in policies.items():
        returns, endings = evaluate(env, act, args.eval_runs, args.eval_seed)
        pitch = endings.count("pitch")
        other = sum(e not in ("ok", "pitch") for e in endings)
        table[name] = {"mean": float(returns.mean()), "worst": float(returns.min()), "pitch": pitch, "other": other}
        print(f"{name:8s} {returns.mean():12.3f} {returns.min():10.3f} {pitch:12d} {other:15d}")
    ppo = table["PPO"]
    beats = ppo["mean"] > table["random"]["mean"] and ppo["mean"] > table["zero"]["mean"]
    print(f"\nPPO beats random and zero action: {beats}; PPO episodes at the pitch limit: {ppo['pitch']}")
    if args.json:
        print(json.dumps({"steps": int(model.num_timesteps), "table": table, "beats": beats}))


if __name__ == "__main__":
    main()
