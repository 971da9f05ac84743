"""N tracking environments stepped at once: the batch path behind Gymnasium's vector API.

``gymnasium.make_vec("auv_mujoco/Tracking-v0", num_envs=N,
vectorization_mode="vector_entry_point", ...)`` makes a
:class:`TrackingVectorEnv`.  Every sub-environment is the
:class:`~auv_mujoco.envs.tracking.TrackingEnv` of the same arguments: the
same observation, reward, termination and truncation (``observation.py``),
bit for bit: one step advances all N in compiled loops over the same
compiled blocks (``envs.kernels``: ``plants.ode.advance`` for Eqs (4)-(5) by
RK4, the LOS errors, the bound), and the reward is summed in the single
environment's order (``observation.effort_reward``, ``tracking_cost``).

Each sub-environment has its own time (its sample count since its reset):

* ``reset(seed=S)`` starts a study of seed S: sub-environment j starts as run
  j of ``auv-track montecarlo --seed S``, and every later episode of any
  sub-environment is the study's next unused run; ``reset(seed=[S_0, ...,
  S_N-1])`` gives sub-environment j a study of its own (an entry None: a
  seed drawn from the env's generator): its episodes are those of a single
  environment reset with seed S_j, then reset without one;
* autoreset (``autoreset_mode``, Gymnasium's ``AutoresetMode`` or its value):
  ``NextStep`` (the default) -- the step after a sub-environment ended
  ignores its action, resets it and returns its first observation with
  reward 0; ``SameStep`` -- the step that ends it returns the next episode's
  first observation, and ``info["final_obs"]`` / ``info["final_info"]`` (with
  the masks ``_final_obs``, ``_final_info``) the ended one's;
  ``Disabled`` -- the caller resets ended ones with
  ``reset(options={"reset_mask": mask})``, and stepping one before is an error;
* ``max_episode_steps`` (``make_vec`` passes the registration's): a
  sub-environment's episode is truncated after that many steps, as the
  single environment's ``TimeLimit``.

``info`` holds ``step`` (the sample index) and ``episode_index`` (arrays over
the sub-environments; ``episode`` is left to Gymnasium's
``RecordEpisodeStatistics``), each with its ``_`` mask, and, on a step where
some sub-environment failed, ``failure`` (an object array of the failure
dicts; ``_failure`` marks which).
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from ..base.errors import ScenarioError
from ..components.plants.ode import failure_reason, plant_kernel
from ..components.uncertainty import UncertaintyStream
from ..core.jit import Entry
from ..engine.batch import RunSet
from ..studies.montecarlo import draw_runs
from .kernels import advance_envs, observe_envs
from .observation import OBS_SIZE, Observer, effort_reward, reward_params, tracking_cost
from .tracking import (
    TrackingEnv,
    check_draw,
    check_dtype,
    check_frame_skip,
    load_env_scenario,
    real_array,
)

# Gymnasium >= 1.1 has the enum; 1.0 (the floor) knows next-step autoreset only, by this name
_AUTORESET = getattr(gymnasium.vector, "AutoresetMode", None)
AUTORESET_MODES = ("NextStep", "SameStep", "Disabled")


def autoreset_value(value):
    """The mode's value ('NextStep', 'SameStep' or 'Disabled') from the enum or its value."""
    name = getattr(value, "value", value)
    if not isinstance(name, str) or name not in AUTORESET_MODES:
        raise ScenarioError(
            "autoreset_mode", value, "gymnasium.vector.AutoresetMode.NEXT_STEP, SAME_STEP or DISABLED (or its value)"
        )
    return name


def _concat(parts):
    return RunSet(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("eta0", "nu0", "seed", "phase", "index")))


class TrackingVectorEnv(gymnasium.vector.VectorEnv):
    """N analytic-plant tracking environments on numpy arrays."""

    metadata = {"render_modes": [], "autoreset_mode": _AUTORESET.NEXT_STEP if _AUTORESET else "NextStep"}

    def __init__(
        self,
        num_envs: int = 1,
        scenario=None,
        overrides=None,
        randomize: bool = True,
        draw=None,
        reward=None,
        record: bool = False,
        render_mode=None,
        render_options=None,
        frame_skip: int = 1,
        dtype="float64",
        autoreset_mode=None,
        max_episode_steps: int | None = None,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ScenarioError("num_envs", num_envs, "an integer >= 1")
        if render_mode is not None:
            raise ScenarioError(
                "render_mode",
                render_mode,
                "None: the vector env does not render (use the single env's rgb_array, or save and auv-track render)",
            )
        self.scenario = load_env_scenario(scenario, overrides, "ode")
        self.num_envs = N = num_envs
        if not isinstance(randomize, (bool, np.bool_)):
            raise ScenarioError("randomize", randomize, "True (Monte-Carlo starts) or False (the scenario's own start)")
        self.randomize = bool(randomize)
        self.ranges = check_draw(draw, "draw")
        self.reward_params = reward_params(reward)
        sim = self.scenario.simulation
        self.dt, self.n_steps, self.substeps = sim.dt, sim.n_steps, sim.substeps
        self.frame_skip = check_frame_skip(frame_skip, self.n_steps)
        self.dtype = check_dtype(dtype)
        mode = autoreset_mode if autoreset_mode is not None else "NextStep"
        self.autoreset_mode = autoreset_mode_value = autoreset_value(mode)
        if _AUTORESET is None and autoreset_mode_value != "NextStep":
            raise ScenarioError("autoreset_mode", mode, "'NextStep' with gymnasium < 1.1 (no AutoresetMode)")
        self.metadata = dict(
            self.metadata,
            autoreset_mode=_AUTORESET(autoreset_mode_value) if _AUTORESET else autoreset_mode_value,
            render_fps=1.0 / (self.dt * self.frame_skip),
        )
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer))
        ):
            raise ScenarioError("max_episode_steps", max_episode_steps, "None or an integer (-1 or >= 1)")
        # -1: no limit (gymnasium.make's spelling for no TimeLimit)
        self.max_episode_steps = None if max_episode_steps in (None, -1) else int(max_episode_steps)
        if self.max_episode_steps is not None and self.max_episode_steps < 1:
            raise ScenarioError("max_episode_steps", max_episode_steps, "None, -1 (no limit) or an integer >= 1")
        self.h = self.dt / self.substeps
        self.limits = np.array(self.scenario.actuators.limits, float)
        self.observer = Observer(self.scenario)
        self.plant = plant_kernel(self.scenario)
        self._advance = Entry(advance_envs)
        self._observe_all = Entry(observe_envs)
        o = self.observer
        self._bound_args = (tuple(float(x) for x in o.lambda1), tuple(float(x) for x in o.lambda2))
        self.single_action_space = spaces.Box(-1.0, 1.0, (3,), self.dtype)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), self.dtype)
        self.action_space = batch_space(self.single_action_space, N)
        self.observation_space = batch_space(self.single_observation_space, N)
        self.render_mode = None
        self._study_seed = None  # the shared study's seed (reset(seed=int)), or None
        self._next_run = 0
        self._env_seeds = None  # per sub-environment studies (reset(seed=list)): their seeds and next runs
        self._env_next = None
        self._k = None
        u = self.scenario.uncertainty
        self._random_delta = u.mode == "random"
        # constant or none: the same 11 values for every run and sample
        self._deltas = np.tile(np.array(UncertaintyStream(u.mode, u.delta, 0).draw(0), float), (N, 1))

    # ------------------------------------------------------------------ episodes
    def _draw(self, idx):
        """The next runs of the studies of sub-environments ``idx`` (or nominal starts)."""
        count = len(idx)
        if not self.randomize:
            return RunSet.nominal(self.scenario, count)
        if self._env_seeds is None:
            runs = draw_runs(self.scenario, count, self.ranges, self._study_seed, start=self._next_run)
            self._next_run += count
            return runs
        parts = []
        for i in idx:
            parts.append(
                draw_runs(self.scenario, 1, self.ranges, int(self._env_seeds[i]), start=int(self._env_next[i]))
            )
            self._env_next[i] += 1
        return _concat(parts)

    def _start(self, idx, runs):
        """Sub-environments ``idx`` (an int array) start the runs ``runs`` (same length)."""
        self._states[idx, :5] = runs.eta0
        self._states[idx, 5:] = runs.nu0
        self._k[idx] = 0
        self._steps[idx] = 0
        self._phase[idx] = runs.phase
        self._episode[idx] = runs.index
        self._prev_action[idx] = np.nan  # the first step transmits every channel
        self._autoreset[idx] = False
        u = self.scenario.uncertainty
        for i, r in zip(idx, runs.seed):
            if self._random_delta:
                self._streams[i] = UncertaintyStream(u.mode, u.delta, int(r))
            s = self._states[i]
            delta0, _ = self.observer.errors(0, tuple(s[:5]), tuple(s[5:]))
            self._s0[i] = self.observer.initial_sign(delta0)
            self._lambda3[i] = self.observer.initial_lambda3(delta0)

    def _seeds(self, seed):
        """A study seed (int), per-env seeds (a list of N ints or None), or None."""
        N = self.num_envs

        def bad():
            return ScenarioError(
                "seed", seed, f"None, an integer >= 0 (one study) or a list of {N} integers >= 0 or None (one each)"
            )

        def is_seed(x):
            return not isinstance(x, (bool, np.bool_)) and isinstance(x, (int, np.integer)) and x >= 0

        if seed is None or is_seed(seed):
            return seed
        if isinstance(seed, (list, tuple, np.ndarray)) and len(seed) == N:
            if all(x is None or is_seed(x) for x in seed):
                return list(seed)
        raise bad()

    def reset(self, *, seed=None, options=None):
        seed = self._seeds(seed)
        if options is not None and not isinstance(options, dict):
            raise ScenarioError("options", options, "None or {'reset_mask': a bool array of shape (num_envs,)}")
        options = dict(options or {})
        unknown = [k for k in options if k != "reset_mask"]
        if unknown:
            raise ScenarioError(
                "options", sorted(map(str, unknown)), "only 'reset_mask' (a bool array of shape (num_envs,))"
            )
        if "reset_mask" in options:
            return self._reset_masked(options["reset_mask"], seed)
        super().reset(seed=seed if isinstance(seed, (int, np.integer)) else None)
        if isinstance(seed, list):
            self._env_seeds = np.array(
                [int(self.np_random.integers(0, 2**31 - 1)) if x is None else int(x) for x in seed], np.int64
            )
            self._env_next = np.zeros(self.num_envs, np.int64)
            self._study_seed = None
        elif seed is not None:
            self._study_seed, self._next_run, self._env_seeds = int(seed), 0, None
        elif self._study_seed is None and self._env_seeds is None:
            self._study_seed = int(self.np_random.integers(0, 2**31 - 1))
        N = self.num_envs
        self._states = np.zeros((N, 10))
        self._k = np.zeros(N, np.int64)
        self._steps = np.zeros(N, np.int64)
        self._phase = np.zeros(N)
        self._episode = np.zeros(N, np.int64)
        self._prev_action = np.full((N, 3), np.nan)
        self._autoreset = np.zeros(N, bool)
        self._streams = [None] * N
        self._s0 = np.ones((N, 3))
        self._lambda3 = np.zeros((N, 3))
        self._obs = np.zeros((N, OBS_SIZE))
        self._distance = np.zeros(N)
        self._finite = np.zeros(N, bool)
        self._codes = np.zeros(N, np.int64)
        idx = np.arange(N)
        self._start(idx, self._draw(idx))
        self._observe()
        return self._obs.astype(self.dtype), self._info()

    def _reset_masked(self, mask, seed):
        N = self.num_envs
        if self._k is None:
            raise gymnasium.error.ResetNeeded("reset() every sub-environment once before a reset_mask")
        if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (N,) and mask.any()):
            raise ScenarioError("options.reset_mask", mask, f"a numpy bool array of shape ({N},) with a True entry")
        if seed is not None:
            raise ScenarioError(
                "seed", seed, "None with a reset_mask (the masked sub-environments start their studies' next runs)"
            )
        idx = np.nonzero(mask)[0]
        self._start(idx, self._draw(idx))
        held = self._obs.copy()
        self._observe()
        self._obs[~mask] = held[~mask]  # the others keep what they showed (an ended one its last finite row)
        info = self._info()
        for key in ("step", "episode_index"):
            info["_" + key] = mask.copy()
        return self._obs.astype(self.dtype), info

    def _info(self):
        N = self.num_envs
        return {
            "step": self._k.copy(),
            "_step": np.ones(N, bool),
            "episode_index": self._episode.copy(),
            "_episode_index": np.ones(N, bool),
        }

    # ------------------------------------------------------------------ step
    def _observe(self):
        """Every observation row at its sub-environment's sample (a non-finite one keeps its last value)."""
        lambda1, lambda2 = self._bound_args
        self._observe_all(
            self.observer.table,
            self._k,
            self._states,
            self.dt,
            self.observer.guidance_args,
            self._s0,
            lambda1,
            lambda2,
            self._lambda3,
            tuple(float(x) for x in self.observer.floor),
            self._obs,
            self._distance,
            self._finite,
        )

    def _uncertainty(self):
        if self._random_delta:
            for i in range(self.num_envs):
                self._deltas[i] = self._streams[i].draw(int(self._k[i]))
        return self._deltas

    def step(self, actions):
        if self._k is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        N = self.num_envs
        a = real_array(actions, "actions", (N, 3), f"an array of shape ({N}, 3) of finite real normalised torques")
        a = np.clip(a, -1.0, 1.0)  # the saturation (6)
        mode = self.autoreset_mode
        restart = np.zeros(N, bool)
        if self._autoreset.any():
            if mode == "Disabled":
                raise gymnasium.error.ResetNeeded(
                    f"sub-environments {np.nonzero(self._autoreset)[0].tolist()} have ended (autoreset_mode "
                    "Disabled): reset them with reset(options={'reset_mask': mask}) before stepping"
                )
            restart = self._autoreset.copy()  # next-step autoreset: these ended on the previous step
            idx = np.nonzero(restart)[0]
            self._start(idx, self._draw(idx))
            held = self._obs.copy()
            self._observe()
            self._obs[~restart] = held[~restart]
        active = ~restart
        rp, dt = self.reward_params, self.dt
        taus = a * self.limits
        n_tx = (a != self._prev_action).sum(axis=1)
        self._prev_action[active] = a[active]
        self._steps[active] += 1
        a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
        reward = np.zeros(N)
        failed = np.zeros(N, bool)
        outside = np.zeros(N, bool)
        failures = {}
        running = active.copy()
        for sub in range(self.frame_skip):  # the action held for frame_skip periods, as the single env
            running &= self._k < self.n_steps
            if not running.any():
                break
            tx = n_tx if sub == 0 else 0
            self._advance(
                self.plant, self._states, self._k, taus, self._uncertainty(), self._phase, self._codes, running
            )
            self._k[running] += 1
            held = self._obs.copy()
            self._observe()
            plant_failed = running & (self._codes != 0)
            now_failed = plant_failed | (running & ~self._finite)
            base = effort_reward(rp, dt, a0, a1, a2, tx)
            obs = self._obs
            track = tracking_cost(rp, dt, self._distance, obs[:, 0], obs[:, 1], obs[:, 2])
            sample = np.where(now_failed, base - rp.failure, base - track)
            reward = np.where(running, reward + sample, reward)
            now_outside = np.zeros(N, bool)
            if rp.terminate_outside_bound:
                now_outside = running & ~now_failed & (np.abs(obs[:, 0:3]) >= obs[:, 3:6]).any(axis=1)
            for i in np.nonzero(now_failed | now_outside)[0]:
                failures[i] = self._failure(i, bool(plant_failed[i]), bool(now_outside[i]))
            kept = running & ~now_failed
            self._obs[~kept] = held[~kept]  # a failed run shows its last finite observation, as the single env
            failed |= now_failed
            outside |= now_outside
            running &= ~(now_failed | now_outside)
        terminated = failed | outside
        limit = self._k >= self.n_steps
        if self.max_episode_steps is not None:
            limit |= self._steps >= self.max_episode_steps
        truncated = active & ~terminated & limit
        info = self._info()
        if failures:
            info["failure"] = np.full(N, None, dtype=object)
            info["_failure"] = np.zeros(N, bool)
            for i, f in failures.items():
                info["failure"][i], info["_failure"][i] = f, True
        ended = terminated | truncated
        out = self._obs.astype(self.dtype)
        if mode == "SameStep" and ended.any():
            final_info = {}
            for key, value in info.items():
                if not key.startswith("_"):
                    final_info[key] = value
                    final_info["_" + key] = info.get("_" + key, np.ones(N, bool)) & ended
            final_obs = np.where(ended[:, None], out, 0).astype(self.dtype)
            idx = np.nonzero(ended)[0]
            self._start(idx, self._draw(idx))
            held = self._obs.copy()
            self._observe()
            self._obs[~ended] = held[~ended]
            out = self._obs.astype(self.dtype)
            info = self._info()  # the new episodes' first sample; the ended ones' info is final_info
            info.update(final_obs=final_obs, _final_obs=ended.copy(), final_info=final_info, _final_info=ended.copy())
        self._autoreset = ended if mode != "SameStep" else np.zeros(N, bool)
        return out, reward, terminated, truncated, info

    def _failure(self, i, plant_failed, outside):
        time = float(self._k[i] * self.dt)
        if outside:
            obs = self._obs[i]
            ch = "uqr"[int(np.argmax(np.abs(obs[0:3]) >= obs[3:6]))]
            return {"time": time, "channel": ch, "reason": "the error reached the bound (transform (24) singular)"}
        if plant_failed:
            return {
                "time": time,
                "channel": "plant",
                "reason": failure_reason(int(self._codes[i]), self._states[i]),
            }
        return {"time": time, "channel": "observation", "reason": "LOS errors (10)-(16) non-finite"}

    def close_extras(self, **kwargs):
        self._k = None


__all__ = ["TrackingEnv", "TrackingVectorEnv"]
