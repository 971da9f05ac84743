"""N tracking environments stepped at once: the batch path behind Gymnasium's vector API.

``gymnasium.make_vec("auv_mujoco/Tracking-v0", num_envs=N,
vectorization_mode="vector_entry_point", ...)`` makes a
:class:`TrackingVectorEnv`.  Every sub-environment is the
:class:`~auv_mujoco.envs.tracking.TrackingEnv` of the same arguments: the
same observation, reward, termination and truncation (``observation.py``);
what differs is that the state of all N lives in numpy arrays (N,) and one
step advances all of them through the same blocks (Eqs (4)-(5) by RK4, the
LOS errors, the bound) with the array namespace ``xp.ARRAY`` -- the batch
path of ``auv_mujoco.batch``.  numpy's vectorised sin/cos/exp may differ
from libm's by an ulp, so a sub-environment agrees with the single
environment to round-off, not bit for bit.

Each sub-environment has its own time (its step count since its reset):

* ``reset(seed=S)`` starts a study of seed S; sub-environment j starts as run
  j of ``auv-track montecarlo --seed S``; every later episode of any
  sub-environment (autoreset) is the study's next unused run;
* autoreset is Gymnasium's next-step mode: after a sub-environment ends
  (terminated or truncated), its next ``step`` ignores the action, resets it
  and returns its first observation with reward 0.

``info`` holds ``step`` and ``episode`` (arrays over the sub-environments)
and, on a step where some sub-environment failed, ``failure`` (an object
array of the failure dicts; ``_failure`` marks which).
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from ..errors import ScenarioError
from ..plants.ode import rk4_step
from ..uncertainty import UncertaintyStream
from ..vehicle import effective_parameters
from ..xp import ARRAY
from .observation import OBS_SIZE, Observer, reward_params
from .tracking import TrackingEnv, load_env_scenario

HALF_PI = 0.5 * math.pi
_AUTORESET = getattr(gymnasium.vector, "AutoresetMode", None)


def array_rhs(scenario):
    """f(t, s, tau, m, d, G) on arrays, t an array of per-run times (the
    plant's own right-hand side caches omega(t) by a scalar t)."""
    from ..disturbance import DISTURBANCES
    from ..vehicle import kinematics, paper_model, roll_constrained_dynamics

    disturbance = DISTURBANCES[scenario.disturbance.model]
    scale = scenario.disturbance.scale
    m44 = scenario.plant.m44
    roll_constrained = scenario.plant.model == "roll-constrained"

    # RK4's two mid-point stages share a time array, and a step's end is the next
    # step's start: keyed by the array's identity (the caller passes the same objects)
    cache = [None, None]

    def rhs(t, s, tau, m, d, G, phase):
        if t is cache[0]:
            omega = cache[1]
        else:
            omega = disturbance(ARRAY, t, scale, phase)
            cache[0], cache[1] = t, omega
        if roll_constrained:
            x, y, z, theta, psi, u, v, w, q, r = s
            return kinematics(ARRAY, theta, psi, u, v, w, q, r) + roll_constrained_dynamics(
                ARRAY, theta, u, v, w, q, r, tau, omega, m, d, G, m44
            )
        return paper_model(ARRAY, s, tau, omega, m, d, G)

    return rhs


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
        from ..montecarlo import DrawRanges
        from ..params import from_table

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
        self.rhs = array_rhs(self.scenario)
        self.single_action_space = spaces.Box(-1.0, 1.0, (3,), np.float64)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float64)
        self.action_space = batch_space(self.single_action_space, N)
        self.observation_space = batch_space(self.single_observation_space, N)
        self.render_mode = None
        self._study_seed = None
        self._next_run = 0
        self._k = None
        v = self.scenario.vehicle
        self._m, self._d, self._restoring = v.m, v.d, v.restoring
        u = self.scenario.uncertainty
        self._random_delta = u.mode == "random"
        if not self._random_delta:  # constant or none: one (m, d, G) for every run and sample
            stream = UncertaintyStream(u.mode, u.delta, 0)
            self._delta_constant = stream.draw(0)
            self._params = effective_parameters(v.m, v.d, v.restoring, self._delta_constant)

    # ------------------------------------------------------------------ episodes
    def _draw(self, count):
        """The next ``count`` runs of the study (or ``count`` nominal starts)."""
        from ..batch import RunSet
        from ..montecarlo import draw_runs

        if not self.randomize:
            return RunSet.nominal(self.scenario, count)
        runs = draw_runs(self.scenario, count, self.ranges, self._study_seed, start=self._next_run)
        self._next_run += count
        return runs

    def _start(self, idx, runs):
        """Sub-environments ``idx`` (an int array) start the runs ``runs`` (same length)."""
        s = self._s
        for j in range(5):
            s[j][idx] = runs.eta0[:, j]
            s[5 + j][idx] = runs.nu0[:, j]
        self._k[idx] = 0
        self._phase[idx] = runs.phase
        self._episode[idx] = runs.index
        self._prev_action[idx] = np.nan  # the first step transmits every channel
        self._failed[idx] = False
        u = self.scenario.uncertainty
        for i, r in zip(idx, runs.seed):
            if self._random_delta:
                self._streams[i] = UncertaintyStream(u.mode, u.delta, int(r))
        eta = tuple(s[j][idx] for j in range(5))
        nu = tuple(s[5 + j][idx] for j in range(5))
        delta0, _ = self.observer.errors(ARRAY, self._k[idx], eta, nu)
        for n, i in enumerate(idx):
            d0 = tuple(float(delta0[c][n]) for c in range(3))
            sign, lam = self.observer.initial_sign(d0), self.observer.initial_lambda3(d0)
            for c in range(3):
                self._s0[c][i] = sign[c]
                self._lambda3[c][i] = lam[c]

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
        self._s = [np.zeros(N) for _ in range(10)]
        self._k = np.zeros(N, np.int64)
        self._phase = np.zeros(N)
        self._episode = np.zeros(N, np.int64)
        self._prev_action = np.full((N, 3), np.nan)
        self._failed = np.zeros(N, bool)
        self._autoreset = np.zeros(N, bool)
        self._streams = [None] * N
        self._s0 = [np.ones(N) for _ in range(3)]
        self._lambda3 = [np.zeros(N) for _ in range(3)]
        self._obs = np.zeros((N, OBS_SIZE))
        self._t = None
        everyone = np.arange(N)
        self._start(everyone, self._draw(N))
        with np.errstate(all="ignore"):
            self._observe(everyone, self._obs)
        return self._obs.copy(), {"step": self._k.copy(), "episode": self._episode.copy()}

    # ------------------------------------------------------------------ step
    def _observe(self, idx, out):
        """Observation rows ``idx``; returns (distance, delta, finite) of those rows."""
        s = self._s
        k = self._k[idx]
        eta = tuple(s[j][idx] for j in range(5))
        nu = tuple(s[5 + j][idx] for j in range(5))
        delta, _ = self.observer.errors(ARRAY, k, eta, nu)
        bound = self.observer.bound(
            ARRAY, k * self.dt, tuple(x[idx] for x in self._s0), tuple(x[idx] for x in self._lambda3)
        )
        ref = self.observer.reference(k)
        pos = (eta[0] - ref[0], eta[1] - ref[1], eta[2] - ref[2])
        columns = delta + bound + nu + pos + (eta[3], np.sin(eta[4]), np.cos(eta[4]))
        rows = np.stack(columns, axis=1)
        finite = np.isfinite(rows).all(axis=1)
        out[idx[finite]] = rows[finite]
        distance = np.sqrt(pos[0] * pos[0] + pos[1] * pos[1] + pos[2] * pos[2])
        return distance, delta, bound, finite

    def _uncertainty(self):
        if not self._random_delta:
            return self._params
        draws = np.array([self._streams[i].draw(int(self._k[i])) for i in range(self.num_envs)])  # (N, 11)
        return effective_parameters(self._m, self._d, self._restoring, tuple(draws.T))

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
        with np.errstate(all="ignore"):
            tau = tuple(a[:, i] * self.limits[i] for i in range(3))
            n_tx = (a != self._prev_action).sum(axis=1)
            self._prev_action = a
            m, d, G = self._uncertainty()
            s = tuple(self._s)
            # the previous step's end-time array, when no sub-environment restarted since
            t = self._t if self._t is not None else self._k * self.dt
            t_next = (self._k + 1) * self.dt
            phase = self._phase
            rhs = self.rhs
            for j in range(self.substeps):
                last = j == self.substeps - 1
                s = rk4_step(
                    lambda tt, ss, ta, mm, dd, GG: rhs(tt, ss, ta, mm, dd, GG, phase),
                    t,
                    s,
                    self.h,
                    tau,
                    m,
                    d,
                    G,
                    t_next if last else None,
                )
                t = t + self.h
            self._t = t_next if not self._autoreset.any() else None
            self._s = list(s)
            self._k = np.minimum(self._k + 1, self.n_steps)  # (an ended one restarts below)
            total = s[0]
            for x in s[1:]:
                total = total + x
            plant_failed = ~np.isfinite(total) | ~(np.abs(s[3]) < HALF_PI)
            everyone = np.arange(N)
            distance, delta, bound, finite = self._observe(everyone, self._obs)
            failed = plant_failed | ~finite
            reward = (
                -self.dt
                * (
                    rp.effort * (a * a).sum(axis=1)
                    + rp.distance * distance
                    + sum(rp.error[i] * np.abs(delta[i]) for i in range(3))
                )
                - rp.transmission * n_tx
            )
            reward = np.where(
                failed, -self.dt * rp.effort * (a * a).sum(axis=1) - rp.transmission * n_tx - rp.failure, reward
            )
            terminated = failed.copy()
            outside = np.zeros(N, bool)
            if rp.terminate_outside_bound:
                outside = ~failed & (
                    (np.abs(delta[0]) >= bound[0]) | (np.abs(delta[1]) >= bound[1]) | (np.abs(delta[2]) >= bound[2])
                )
                terminated |= outside
            truncated = (self._k >= self.n_steps) & ~terminated
        info = {"step": self._k.copy(), "episode": self._episode.copy()}
        if failed.any() or outside.any():
            info["failure"] = np.full(N, None, dtype=object)
            info["_failure"] = failed | outside
            for i in np.nonzero(failed | outside)[0]:
                time = float(self._k[i] * self.dt)
                if outside[i]:
                    ch = "uqr"[int(np.argmax([abs(delta[c][i]) >= bound[c][i] for c in range(3)]))]
                    info["failure"][i] = {
                        "time": time,
                        "channel": ch,
                        "reason": "the error reached the bound (transform (24) singular)",
                    }
                elif plant_failed[i]:
                    state = tuple(float(x[i]) for x in s)
                    reason = (
                        f"pitch theta = {state[3]:.4f} rad reached +-pi/2 (Assumption 4)"
                        if math.isfinite(sum(state))
                        else f"non-finite (diverged) state {state}"
                    )
                    info["failure"][i] = {"time": time, "channel": "plant", "reason": reason}
                else:
                    info["failure"][i] = {
                        "time": time,
                        "channel": "observation",
                        "reason": "LOS errors (10)-(16) non-finite",
                    }
        if restart.any():  # next-step autoreset: these ended on the previous step
            idx = np.nonzero(restart)[0]
            self._start(idx, self._draw(idx.size))
            with np.errstate(all="ignore"):
                self._observe(idx, self._obs)
            reward[idx] = 0.0
            terminated[idx] = False
            truncated[idx] = False
            info["step"][idx] = 0
            info["episode"][idx] = self._episode[idx]
            if "failure" in info:
                info["failure"][idx] = None
                info["_failure"][idx] = False
        self._autoreset = terminated | truncated
        return self._obs.copy(), reward, terminated, truncated, info

    def close_extras(self, **kwargs):
        self._k = None


__all__ = ["TrackingEnv", "TrackingVectorEnv"]
