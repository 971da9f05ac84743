"""N tracking environments stepped at once: the batch path behind Gymnasium's vector API.

``gymnasium.make_vec("auv_mujoco/Tracking-v0", num_envs=N,
vectorization_mode="vector_entry_point", ...)`` makes a
:class:`TrackingVectorEnv`.  Every sub-environment is the
:class:`~auv_mujoco.envs.tracking.TrackingEnv` of the same arguments: the
same observation, reward, termination and truncation (``observation.py``);
what differs is that the state of all N lives in arrays and one step
advances all of them in compiled loops over the same compiled blocks
(``envs.kernels``: ``plants.ode.advance`` for Eqs (4)-(5) by RK4, the LOS
errors, the bound), so a sub-environment computes the single environment's
numbers.

Each sub-environment has its own time (its step count since its reset):

* ``reset(seed=S)`` starts a study of seed S; sub-environment j starts as run
  j of ``auv-track montecarlo --seed S``; every later episode of any
  sub-environment (autoreset) is the study's next unused run;
* autoreset is Gymnasium's next-step mode: after a sub-environment ends
  (terminated or truncated), its next ``step`` ignores the action, resets it
  and returns its first observation with reward 0.

``info`` holds ``step`` and ``episode_index`` (arrays over the sub-environments; ``episode`` is left to
Gymnasium's ``RecordEpisodeStatistics``)
and, on a step where some sub-environment failed, ``failure`` (an object
array of the failure dicts; ``_failure`` marks which).
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from ..base.errors import ScenarioError
from ..base.params import from_table
from ..components.plants.ode import failure_reason, plant_kernel
from ..components.uncertainty import UncertaintyStream
from ..core.jit import Entry
from ..engine.batch import RunSet
from ..studies.montecarlo import DrawRanges, draw_runs
from .kernels import advance_envs, observe_envs
from .observation import OBS_SIZE, Observer, reward_params
from .tracking import TrackingEnv, load_env_scenario

_AUTORESET = getattr(gymnasium.vector, "AutoresetMode", None)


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
        self.randomize = bool(randomize)
        self.ranges = (
            draw
            if isinstance(draw, DrawRanges)
            else DrawRanges()
            if draw is None
            else from_table(DrawRanges, draw, "draw")
        )
        self.reward_params = reward_params(reward)
        sim = self.scenario.simulation
        self.dt, self.n_steps, self.substeps = sim.dt, sim.n_steps, sim.substeps
        self.h = self.dt / self.substeps
        self.limits = np.array(self.scenario.actuators.limits, float)
        self.observer = Observer(self.scenario)
        self.plant = plant_kernel(self.scenario)
        self._advance = Entry(advance_envs)
        self._observe_all = Entry(observe_envs)
        o = self.observer
        self._bound_args = (tuple(float(x) for x in o.lambda1), tuple(float(x) for x in o.lambda2))
        self.single_action_space = spaces.Box(-1.0, 1.0, (3,), np.float64)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float64)
        self.action_space = batch_space(self.single_action_space, N)
        self.observation_space = batch_space(self.single_observation_space, N)
        self.render_mode = None
        self._study_seed = None
        self._next_run = 0
        self._k = None
        u = self.scenario.uncertainty
        self._random_delta = u.mode == "random"
        # constant or none: the same 11 values for every run and sample
        self._deltas = np.tile(np.array(UncertaintyStream(u.mode, u.delta, 0).draw(0), float), (N, 1))

    # ------------------------------------------------------------------ episodes
    def _draw(self, count):
        """The next ``count`` runs of the study (or ``count`` nominal starts)."""
        if not self.randomize:
            return RunSet.nominal(self.scenario, count)
        runs = draw_runs(self.scenario, count, self.ranges, self._study_seed, start=self._next_run)
        self._next_run += count
        return runs

    def _start(self, idx, runs):
        """Sub-environments ``idx`` (an int array) start the runs ``runs`` (same length)."""
        self._states[idx, :5] = runs.eta0
        self._states[idx, 5:] = runs.nu0
        self._k[idx] = 0
        self._phase[idx] = runs.phase
        self._episode[idx] = runs.index
        self._prev_action[idx] = np.nan  # the first step transmits every channel
        u = self.scenario.uncertainty
        for i, r in zip(idx, runs.seed):
            if self._random_delta:
                self._streams[i] = UncertaintyStream(u.mode, u.delta, int(r))
            s = self._states[i]
            delta0, _ = self.observer.errors(0, tuple(s[:5]), tuple(s[5:]))
            self._s0[i] = self.observer.initial_sign(delta0)
            self._lambda3[i] = self.observer.initial_lambda3(delta0)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if options:
            raise ScenarioError("options", options, "none (the vector env resets every sub-environment)")
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
                raise ScenarioError("seed", seed, "an integer (the study seed) or None")
            self._study_seed, self._next_run = int(seed), 0
        elif self._study_seed is None:
            self._study_seed = int(self.np_random.integers(0, 2**31 - 1))
        N = self.num_envs
        self._states = np.zeros((N, 10))
        self._k = np.zeros(N, np.int64)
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
        self._start(np.arange(N), self._draw(N))
        self._observe()
        return self._obs.copy(), {"step": self._k.copy(), "episode_index": self._episode.copy()}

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
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (N, 3) or not np.all(np.isfinite(a)):
            raise ScenarioError("actions", f"shape {a.shape}", f"({N}, 3) finite normalised torques")
        a = np.clip(a, -1.0, 1.0)  # the saturation (6)
        restart = self._autoreset
        rp = self.reward_params
        taus = a * self.limits
        n_tx = (a != self._prev_action).sum(axis=1)
        self._prev_action = a
        # an ended sub-environment is stepped too (its result is discarded below): keep k in the table
        self._k = np.minimum(self._k, self.n_steps - 1)
        restarting = bool(restart.any())
        self._advance(self.plant, self._states, self._k, taus, self._uncertainty(), self._phase, self._codes)
        self._k += 1
        plant_failed = self._codes != 0
        self._observe()
        observation_failed = ~self._finite & ~plant_failed
        failed = plant_failed | observation_failed
        effort = (a * a).sum(axis=1)
        obs = self._obs
        delta, bound = obs[:, 0:3], obs[:, 3:6]
        reward = -self.dt * (rp.effort * effort + rp.distance * self._distance + np.abs(delta) @ np.asarray(rp.error))
        reward -= rp.transmission * n_tx
        if failed.any():
            reward = np.where(failed, -self.dt * rp.effort * effort - rp.transmission * n_tx - rp.failure, reward)
        terminated = failed.copy()
        outside = np.zeros(N, bool)
        if rp.terminate_outside_bound:
            outside = ~failed & (np.abs(delta) >= bound).any(axis=1)
            terminated |= outside
        truncated = (self._k >= self.n_steps) & ~terminated
        info = {"step": self._k.copy(), "episode_index": self._episode.copy()}
        ended = failed | outside
        if restarting:
            ended &= ~restart
        if ended.any():
            info["failure"] = np.full(N, None, dtype=object)
            info["_failure"] = ended
            for i in np.nonzero(ended)[0]:
                time = float(self._k[i] * self.dt)
                if outside[i]:
                    ch = "uqr"[int(np.argmax(np.abs(delta[i]) >= bound[i]))]
                    info["failure"][i] = {
                        "time": time,
                        "channel": ch,
                        "reason": "the error reached the bound (transform (24) singular)",
                    }
                elif plant_failed[i]:
                    info["failure"][i] = {
                        "time": time,
                        "channel": "plant",
                        "reason": failure_reason(int(self._codes[i]), self._states[i]),
                    }
                else:
                    info["failure"][i] = {
                        "time": time,
                        "channel": "observation",
                        "reason": "LOS errors (10)-(16) non-finite",
                    }
        if restarting:  # next-step autoreset: these ended on the previous step
            idx = np.nonzero(restart)[0]
            self._start(idx, self._draw(idx.size))
            self._observe()
            reward[idx] = 0.0
            terminated[idx] = False
            truncated[idx] = False
            info["step"][idx] = 0
            info["episode_index"][idx] = self._episode[idx]
        self._autoreset = terminated | truncated
        return self._obs.copy(), reward, terminated, truncated, info

    def close_extras(self, **kwargs):
        self._k = None


__all__ = ["TrackingEnv", "TrackingVectorEnv"]
