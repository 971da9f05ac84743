"""Gymnasium environments: the paper's tracking task, ``frame_skip`` sampling periods a step.

``auv_mujoco/Tracking-v0`` drives the analytic plant (Eqs 4-5, RK4),
``auv_mujoco/TrackingMuJoCo-v0`` the MuJoCo plant; both read a scenario::

    import gymnasium as gym
    import auv_mujoco  # registers the environments

    env = gym.make("auv_mujoco/Tracking-v0", scenario="paper-random",
                   overrides={"simulation.duration": 10.0}, reward={"effort": 0.0})
    obs, info = env.reset(seed=3)

* action: the three torques (tau_u, tau_q, tau_r) normalised by
  ``actuators.limits`` to [-1, 1] (values outside are clipped: that is the
  saturation (6)), held over the step (ZOH), as the paper's loop holds them;
  ``frame_skip=F`` (default 1) holds it for F sampling periods, a step's
  reward the sum of theirs, ``metadata["render_fps"]`` = 1 / (F dt);
  ``dtype="float32"`` gives float32 spaces;
* observation, reward, termination, truncation: ``observation.py``
  (``docs/gymnasium.md`` has the table);
* ``reset(seed=S)`` starts a study of seed S: episode i after it draws the
  initial state, the disturbance phase and the uncertainty seed of run i of
  ``auv-track montecarlo --seed S`` (``montecarlo.draw_runs``); without a
  seed the next episode is the study's next run.  ``randomize=False`` (or
  ``options={"nominal": True}``) starts from the scenario's own state, seed
  and phase instead: what ``auv-track run`` runs.  ``options={"draw": {...}}``
  changes the draw ranges (the keys of ``--draw``) for that reset.

``info`` holds the raw state (``t``, ``eta``, ``nu``, ``reference``), which
the baseline policies (``policies.py``) read, the step's ``transmissions``
and the ``failure`` that ended the episode, if any.  ``episode_results()``
returns the episode so far as a :class:`~auv_mujoco.engine.results.Results`, which
``save``, ``auv-track render`` and ``auv-track figures`` take.
"""

from __future__ import annotations

import math
import os
import time as _time

import gymnasium
import numpy as np
from gymnasium import spaces

from ..base.errors import ScenarioError, SimulationFailure
from ..components.uncertainty import UncertaintyStream
from ..engine.results import Results, column_layout
from . import DEFAULT_EPISODE_STEPS, IDS
from .observation import OBS_SIZE, Observer, effort_reward, reward_params, tracking_cost

LAYOUT = column_layout(("delta", "bound"))
DTYPES = {"float64": np.float64, "float32": np.float32}
RESET_OPTIONS = "keys 'nominal' (a bool) and 'draw' (a table of --draw ranges, e.g. {'position': 1.0})"


def check_frame_skip(frame_skip, n_steps):
    """The number of sampling periods one step holds the action for: an int in [1, n_steps]."""
    if isinstance(frame_skip, bool) or not isinstance(frame_skip, (int, np.integer)) or not 1 <= frame_skip <= n_steps:
        raise ScenarioError(
            "frame_skip", frame_skip, f"an integer in [1, {n_steps}] (sampling periods per step; 1 = the paper's loop)"
        )
    return int(frame_skip)


def check_dtype(dtype):
    """'float64' or 'float32' (a numpy dtype or its name): the spaces' and the observations' dtype."""
    try:
        name = np.dtype(dtype).name if not isinstance(dtype, str) else dtype
    except TypeError:
        name = None
    if name not in DTYPES:
        raise ScenarioError("dtype", dtype, "'float64' (the default) or 'float32' (what most RL libraries use)")
    return DTYPES[name]


def real_array(value, field, shape, allowed):
    """``value`` as a float64 array of ``shape`` with finite entries, or ScenarioError naming ``field``:
    complex, boolean, string and object values are refused (numpy would drop an imaginary part silently)."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.dtype.kind not in "iuf" or arr.shape != shape:
        described = f"shape {arr.shape}, dtype {arr.dtype}" if arr is not None else type(value).__name__
        raise ScenarioError(field, described, allowed)
    arr = arr.astype(np.float64)
    if not np.all(np.isfinite(arr)):
        raise ScenarioError(field, value, allowed)
    return arr


def check_draw(draw, field):
    """Draw ranges from None, a DrawRanges, a table {key: value} or a list of 'key=value' strings."""
    from ..base.params import from_table
    from ..studies.montecarlo import DrawRanges, parse_draws

    if draw is None or isinstance(draw, DrawRanges):
        return draw or DrawRanges()
    if isinstance(draw, dict):
        return from_table(DrawRanges, draw, field)
    if isinstance(draw, (list, tuple)) and all(isinstance(x, str) for x in draw):
        return parse_draws(draw)
    raise ScenarioError(
        field, draw, "a table of draw ranges {'position': 1.0, ...} (the keys of --draw) or a list of 'key=value'"
    )


class TorqueAction(np.ndarray):
    """A normalised action that also carries the torques it stands for.

    a = tau / limit rounds, and round(a) * limit is not always tau again
    (with limit = 200 some torques are not the product of any float): a
    difference of one ulp, which the event-triggered loop amplifies to
    centimetres over 40 s.  A policy that computes torques (``PaperPolicy``)
    returns this array; ``step`` uses ``torque`` when it agrees with the
    normalised values to 1e-12 and scales the normalised values otherwise,
    so it is an ordinary Box action to everything else.
    """

    def __new__(cls, torque, limits):
        obj = np.array([t / lim for t, lim in zip(torque, limits)], np.float64).view(cls)
        obj.torque = tuple(float(t) for t in torque)
        return obj

    def __array_finalize__(self, obj):
        self.torque = getattr(obj, "torque", None)


def load_env_scenario(scenario=None, overrides=None, plant: str = "ode"):
    """A validated scenario from a Scenario, a file or embedded name, or None
    (the embedded default), with ``overrides`` ({key: value} or ``--set``
    strings) and ``plant.name`` set to ``plant``."""
    from ..schema.scenario import Scenario, controller_alone, load_scenario

    if isinstance(overrides, dict):
        items = list(overrides.items())
    elif overrides is None:
        items = []
    elif isinstance(overrides, (list, tuple)):
        items = list(overrides)
    else:
        raise ScenarioError("overrides", overrides, "a dict {'section.key': value} or a list of 'section.key=value'")
    items.append(("plant.name", plant))
    loaded = scenario.with_overrides(items) if isinstance(scenario, Scenario) else load_scenario(scenario, items)
    if loaded.capture.mode == "planned":  # the agent is in the controller's place: nothing to hand over to
        raise ScenarioError("capture.mode", loaded.capture.mode, "'off' or 'auto' in the Gymnasium environments")
    return controller_alone(loaded)  # the scenario the agent flies: "auto" is "off" here


class TrackingEnv(gymnasium.Env):
    """The closed loop of Fig. 2 with the agent in place of controller and trigger."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1000}
    PLANT = "ode"

    def __init__(
        self,
        scenario=None,
        overrides=None,
        randomize: bool = True,
        draw=None,
        reward=None,
        record: bool = True,
        render_mode: str | None = None,
        render_options=None,
        frame_skip: int = 1,
        dtype="float64",
    ):
        from ..io.render import RenderOptions

        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ScenarioError(
                "render_mode", render_mode, "None or one of " + ", ".join(self.metadata["render_modes"])
            )
        self.scenario = load_env_scenario(scenario, overrides, self.PLANT)
        if not isinstance(randomize, (bool, np.bool_)):
            raise ScenarioError("randomize", randomize, "True (Monte-Carlo starts) or False (the scenario's own start)")
        self.randomize = bool(randomize)
        self.ranges = check_draw(draw, "draw")
        self.reward_params = reward_params(reward)
        self.record = bool(record)
        self.render_mode = render_mode
        self.render_options = RenderOptions.from_dict({"panel": False, **(render_options or {})})
        sim = self.scenario.simulation
        self.dt, self.n_steps = sim.dt, sim.n_steps
        self.frame_skip = check_frame_skip(frame_skip, self.n_steps)
        # steps in an episode (the last one holds the action for fewer periods when frame_skip does not divide)
        self.episode_steps = -(-self.n_steps // self.frame_skip)
        # one step is frame_skip sampling periods: a video of one frame a step plays in simulated time
        self.metadata = dict(self.metadata, render_fps=1.0 / (self.dt * self.frame_skip))
        self.dtype = check_dtype(dtype)
        self.limits = tuple(float(x) for x in self.scenario.actuators.limits)
        self.observer = Observer(self.scenario)
        self.action_space = spaces.Box(-1.0, 1.0, (3,), self.dtype)
        self.observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), self.dtype)
        self._study_seed = None
        self._episode = 0
        self.log = None
        self.plant = None
        self.member = None
        self._k = None
        self._renderer = None
        self._closed = False
        self._steps = 0
        self.episode_index = None

    def __getstate__(self):
        """What ``copy.deepcopy`` and ``pickle`` keep: everything but the renderer and viewer (GL contexts,
        threads: a copy makes its own when it renders) and the plant (compiled code, MuJoCo's data), which
        the copy rebuilds by replaying the episode's torques (``_replay_plant``): the same state, bit for bit."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        if "_viewer" in state:
            state["_viewer"] = None
        state["plant"] = None
        state["_replay"] = self.plant is not None
        return state

    def __setstate__(self, state):
        replay = state.pop("_replay", False)
        self.__dict__.update(state)
        if replay:
            self._replay_plant()

    def _replay_plant(self):
        from ..engine.simulation import make_plant

        member = self.member
        self.plant = make_plant(member)
        self.plant.reset(member.initial.eta, member.initial.nu, 0.0)
        stream = UncertaintyStream(member.uncertainty.mode, member.uncertainty.delta, member.simulation.seed)
        for k, tau in enumerate(self._torques):
            self.plant.advance(tau, stream.draw(k))

    # ------------------------------------------------------------------ episode
    def reset(self, *, seed=None, options=None):
        from ..engine.simulation import make_plant
        from ..studies.montecarlo import draw_runs

        if seed is not None and (isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer))):
            raise ScenarioError("seed", seed, "an integer >= 0 (the study seed) or None")
        if seed is not None and seed < 0:
            raise ScenarioError("seed", seed, "an integer >= 0 (the study seed) or None")
        if options is not None and not isinstance(options, dict):
            raise ScenarioError("options", options, "None or a dict with " + RESET_OPTIONS)
        options = dict(options or {})
        unknown = [k for k in options if k not in ("nominal", "draw")]
        if unknown:
            raise ScenarioError("options", sorted(map(str, unknown)), RESET_OPTIONS)
        nominal = options.get("nominal", not self.randomize)
        if not isinstance(nominal, (bool, np.bool_)):
            raise ScenarioError(
                "options.nominal", nominal, "True (the scenario's own start) or False (a Monte-Carlo start)"
            )
        ranges = self.ranges if "draw" not in options else check_draw(options["draw"], "options.draw")
        self._warn_if_cut_short()
        super().reset(seed=None if seed is None else int(seed))
        if seed is not None:
            self._study_seed, self._episode = int(seed), 0
        elif self._study_seed is None:
            self._study_seed = int(self.np_random.integers(0, 2**31 - 1))
        if nominal:
            member = self.scenario
        else:
            runs = draw_runs(self.scenario, 1, ranges, self._study_seed, start=self._episode)
            member = runs.member_scenario(self.scenario, 0)
        self.episode_index = self._episode
        self._episode += 1
        if self.plant is not None:
            self.plant.close()
        self._close_renderer()
        self.member = member
        self._closed = False
        self._steps = 0
        self._state_failed = False
        self.plant = make_plant(member)
        self._plant_name = type(self.plant).__name__
        state = self.plant.reset(member.initial.eta, member.initial.nu, 0.0)
        self.uncertainty = UncertaintyStream(member.uncertainty.mode, member.uncertainty.delta, member.simulation.seed)
        self._k = 0
        self._state = state
        self._torques = []  # the torques of every sample the plant has advanced over (a copy replays them)
        self._previous = None
        self.failure = None
        self.log = np.zeros((self.n_steps + 1, LAYOUT.width)) if self.record else None
        self._rows = 0
        delta0, _ = self.observer.errors(0, state.eta, state.nu)
        self._s0 = self.observer.initial_sign(delta0)
        self._lambda3 = self.observer.initial_lambda3(delta0)
        obs, _, self._target, self._delta, self._bound = self._observe(0, state)
        self._obs = obs
        if self.render_mode == "human":
            self._human_frame(reset=True)
        return obs, self._info(0, state, 0)

    def _observe(self, k, state):
        """(observation, distance, target, delta, bound) at sample k."""
        delta, target = self.observer.errors(k, state.eta, state.nu)
        bound = self.observer.bound(k * self.dt, self._s0, self._lambda3)
        ref = self.observer.reference(k)
        eta, nu = state.eta, state.nu
        pos = (eta[0] - ref[0], eta[1] - ref[1], eta[2] - ref[2])
        obs = np.array(delta + bound + tuple(nu) + pos + (eta[3], math.sin(eta[4]), math.cos(eta[4])), self.dtype)
        # x * x, as the compiled kernel (envs.kernels.observe_envs) computes it: Python's x ** 2 differs from it
        # in the last bit for about 1 in 1,000 values
        return obs, math.sqrt(pos[0] * pos[0] + pos[1] * pos[1] + pos[2] * pos[2]), target, delta, bound

    def _info(self, k, state, transmissions):
        return {
            "t": k * self.dt,
            "step": k,
            "eta": state.eta,
            "nu": state.nu,
            "reference": self.observer.reference(k),
            "transmissions": transmissions,
            "failure": self.failure,
            "episode_index": self.episode_index,
            "uncertainty_seed": self.member.simulation.seed,
            "disturbance_phase": float(self.member.disturbance.phase),
        }

    def _log_row(self, k, state, tau, fired, saturated, delta_unc):
        if self.log is None:
            return
        z3 = (0.0, 0.0, 0.0)
        self.log[k] = (
            (k * self.dt,)
            + tuple(state.eta)
            + tuple(state.nu)
            + self.observer.reference(k)
            + tuple(self._target)
            + tuple(self._delta)
            + tuple(self._bound)
            + tau
            + tau
            + tau
            + fired
            + z3
            + saturated
            + tuple(delta_unc)
        )
        self._rows = k + 1

    def step(self, action):
        if self._closed:
            raise gymnasium.error.ResetNeeded("the environment was closed: call reset() to start a new episode")
        if self._k is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        if self._k >= self.n_steps or self.failure is not None:
            raise gymnasium.error.ResetNeeded("the episode has ended: call reset()")
        a = real_array(action, "action", (3,), "three finite real numbers (normalised torques, clipped to [-1, 1])")
        a = [1.0 if x > 1.0 else (max(x, -1.0)) for x in a.tolist()]  # the saturation (6)
        lim = self.limits
        tau = (a[0] * lim[0], a[1] * lim[1], a[2] * lim[2])
        exact = getattr(action, "torque", None)
        if exact is not None and all(abs(exact[i] - tau[i]) <= 1e-12 * lim[i] for i in range(3)):
            tau = exact
        prev = self._previous
        fired = (
            (1.0, 1.0, 1.0)
            if prev is None
            else (float(a[0] != prev[0]), float(a[1] != prev[1]), float(a[2] != prev[2]))
        )
        self._previous = a
        saturated = (float(abs(a[0]) >= 1.0), float(abs(a[1]) >= 1.0), float(abs(a[2]) >= 1.0))
        n_tx = transmissions = int(sum(fired))
        self._steps += 1
        # the action is held for frame_skip sampling periods (fewer at the episode's end); the rewards of the
        # periods are summed in order (the vector env sums them in the same order)
        reward, terminated = 0.0, False
        for _ in range(min(self.frame_skip, self.n_steps - self._k)):
            r, terminated = self._sample(a, tau, fired, saturated, n_tx)
            reward = reward + r
            fired, n_tx = (0.0, 0.0, 0.0), 0  # the action is sent once: the later periods transmit nothing
            if terminated:
                break
        k = self._k
        if self._state_failed:  # the last finite state, at the sample before the failure
            info = self._info(k - 1, self._state, transmissions)
            info["t"] = k * self.dt
        else:
            info = self._info(k, self._state, transmissions)
        truncated = k >= self.n_steps and not terminated
        if self.render_mode == "human":
            self._human_frame()
        return self._obs.copy(), float(reward), terminated, truncated, info

    def _sample(self, a, tau, fired, saturated, n_tx):
        """One sampling period with the torques ``tau`` held: (reward, terminated)."""
        k = self._k
        delta_unc = self.uncertainty.draw(k)
        self._log_row(k, self._state, tau, fired, saturated, delta_unc)
        rp = self.reward_params
        reward = effort_reward(rp, self.dt, a[0], a[1], a[2], n_tx)
        self._state_failed = False
        try:
            state = self.plant.advance(tau, delta_unc)
            obs, distance, target, delta, bound = self._observe(k + 1, state)
        except SimulationFailure as err:
            self.failure = {"time": (k + 1) * self.dt, "channel": err.channel, "reason": err.reason}
        except (ArithmeticError, ValueError) as err:  # the LOS errors are singular exactly on the target
            self.failure = {
                "time": (k + 1) * self.dt,
                "channel": "observation",
                "reason": f"LOS errors (10)-(16): {type(err).__name__}: {err}",
            }
        self._k = k + 1
        if self.failure is not None:  # the observation and the state stay the last finite ones
            self._state_failed = True
            return reward - rp.failure, True
        self._state, self._obs = state, obs
        self._torques.append(tau)
        self._target, self._delta, self._bound = target, delta, bound
        reward = reward - tracking_cost(rp, self.dt, distance, delta[0], delta[1], delta[2])
        terminated = False
        if rp.terminate_outside_bound:
            outside = [i for i in range(3) if not abs(delta[i]) < bound[i]]
            if outside:
                ch = "uqr"[outside[0]]
                self.failure = {
                    "time": (k + 1) * self.dt,
                    "channel": ch,
                    "reason": "the error reached the bound (transform (24) singular)",
                }
                terminated = True
        if self._k >= self.n_steps or terminated:  # the last sample: logged with the action held
            self._log_row(self._k, state, tau, (0.0, 0.0, 0.0), saturated, delta_unc)
        return reward, terminated

    def _warn_if_cut_short(self):
        """The registration's TimeLimit cuts an episode longer than the default's without a word: say so."""
        k = self._k
        if k is None or self.failure is not None or k >= self.n_steps or self._steps != DEFAULT_EPISODE_STEPS:
            return
        spec = getattr(self, "spec", None)
        if spec is None or spec.id not in IDS:
            return
        import warnings

        warnings.warn(
            f"the episode was cut at step {self._steps} (t = {k * self.dt:g} s of simulation.duration = "
            f"{self.n_steps * self.dt:g} s) by the registration's max_episode_steps = {DEFAULT_EPISODE_STEPS}: "
            f"pass max_episode_steps={self.episode_steps} to gymnasium.make for whole episodes",
            stacklevel=3,
        )

    # ------------------------------------------------------------------ outputs
    def episode_results(self) -> Results:
        """The episode so far (every sample logged when ``record=True``)."""
        if self.member is None:
            raise gymnasium.error.ResetNeeded("episode_results(): no episode yet, call reset() first")
        if self.log is None:
            raise ScenarioError("record", self.record, "record=True (the default) to keep the episode's samples")
        return Results(
            log=self.log[: self._rows].copy(),
            layout=LAYOUT,
            scenario=self.member.to_dict(),
            failure=self.failure,
            plant=self._plant_name,
            extra={"source": "gymnasium", "episode": self.episode_index},
        )

    def render(self):
        """``rgb_array``: the scene of ``auv-track render`` (reference path,
        LOS target, trail; ``render_options`` as its options) at the current
        sample.  The renderer is made once per episode (~0.5 s) and each
        frame then costs ~40 ms on a software renderer."""
        if self.render_mode != "rgb_array":
            return None
        if self.log is None or self._k is None:
            raise ScenarioError("render", self.render_mode, "record=True and a reset() episode")
        if self._rows <= self._k:  # the current sample, with no action yet
            self._log_row(self._k, self._state, (0.0, 0.0, 0.0), (0.0,) * 3, (0.0,) * 3, (0.0,) * 11)
        if self._renderer is None:
            from ..io.render import RunRenderer

            # rows not yet run hold the reference, so that the overview frames the whole path
            ahead = self.observer.table[self._rows :]
            self.log[self._rows :, LAYOUT.slice("eta")][:, :3] = ahead[:, 0:3]
            self.log[self._rows :, LAYOUT.slice("reference")] = ahead[:, 0:3]
            self.log[self._rows :, LAYOUT.slice("target")] = ahead[:, 0:3]
            self.log[self._rows :, 0] = np.arange(self._rows, self.n_steps + 1) * self.dt
            live = Results(log=self.log, layout=LAYOUT, scenario=self.member.to_dict(), plant=self._plant_name)
            self._renderer = RunRenderer(live, self.render_options)
            self._drawn = self._rows
        self._renderer.update_samples(self._drawn - 1, self._rows)
        self._drawn = self._rows
        return self._renderer.frame_at(self._rows - 1).copy()

    def _close_renderer(self):
        if getattr(self, "_renderer", None) is not None:
            self._renderer.close()
        self._renderer = None

    def _human_frame(self, reset=False):
        pass

    def close(self):
        """Release the plant and the renderer; a later reset() starts a new episode."""
        self._close_renderer()
        if self.plant is not None:
            self.plant.close()
            self.plant = None
        self._closed = True


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class TrackingMuJoCoEnv(TrackingEnv):
    """The same task on the MuJoCo plant; ``render_mode="human"`` opens mujoco's viewer."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 1000}
    VIEWER_FPS = 30.0  # how often the human viewer redraws (wall seconds), whatever the step
    PLANT = "mujoco"

    def __init__(self, *args, render_mode=None, **kwargs):
        # "human" is offered only where there is a display (so check_env passes headless)
        self.metadata = dict(self.metadata, render_modes=["rgb_array"] + (["human"] if has_display() else []))
        if render_mode == "human" and not has_display():
            raise ScenarioError(
                "render_mode",
                "human",
                "a display (neither DISPLAY nor WAYLAND_DISPLAY is set); headless, use render_mode='rgb_array'",
            )
        self._viewer = None
        super().__init__(*args, render_mode=render_mode, **kwargs)

    def _human_frame(self, reset=False):
        from mujoco import viewer as mujoco_viewer

        if self._viewer is None or reset:
            if self._viewer is not None:
                self._viewer.close()
            self._viewer = mujoco_viewer.launch_passive(self.plant.model, self.plant.data)
            self._wall0, self._frame = _time.perf_counter(), 0
        t = self._k * self.dt
        if t + 1e-12 >= self._frame / self.VIEWER_FPS and self._viewer.is_running():
            self._viewer.sync()
            self._frame += 1
            lag = t - (_time.perf_counter() - self._wall0)
            if lag > 0:
                _time.sleep(lag)  # real time

    def close(self):
        if getattr(self, "_viewer", None) is not None:
            self._viewer.close()
            self._viewer = None
        super().close()
