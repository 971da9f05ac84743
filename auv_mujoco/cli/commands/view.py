"""``auv-track view``: a run in MuJoCo's interactive viewer, replayed or live.

    auv-track view runs/paper-ode              # replay a saved run (either plant)
    auv-track view --scenario paper-random     # run one live: the closed loop as MuJoCo's control callback
    auv-track view runs/paper-ode --seconds 10  # close by itself after 10 s

The reference path p_h (green), the vehicle's trail (orange) and the target
(red: the LOS target point of a saved run; p_h(t) live), with a line from the
vehicle to it, are drawn into the viewer's scene; the camera follows the
vehicle.  Keys: space pauses and resumes, + / - double and halve the speed
(simulated seconds per wall second), backspace starts again.  Live, the loop
is ``auv_mujoco.engine.mjcb`` (the same sample-and-hold controller as
``auv-track run --plant mujoco``), stepped as fast as the speed asks and the
machine allows.

The viewer needs a display: without one (no DISPLAY or WAYLAND_DISPLAY)
this is bad input (exit 2) and nothing is simulated; on a headless machine
use ``auv-track render``, or ``xvfb-run auv-track view ...``.  A display that is set but dead (no X
server there) is exit 4, as render's missing OpenGL backend, before anything is loaded.  A live run
that fails (a singular transform, a MuJoCo warning) stops, says so, and the
command exits 3 when the window closes.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from ...base.errors import EXIT_NO_GL, EXIT_OK, EXIT_RUN_FAILED, ScenarioError
from ._common import add_scenario_arguments, scenario_from_args

NAME = "view"
HELP = "watch a saved run (RUN_DIR) or a live one (--scenario) in MuJoCo's interactive viewer"

FRAME_S = 1.0 / 30.0  # redraw period (wall seconds)
LIVE_BUDGET_S = 0.8 * FRAME_S  # at most this much wall time stepping physics per frame
PATH_POINTS = 200
KEY_SPACE, KEY_MINUS, KEY_EQUAL, KEY_BACKSPACE, KEY_KP_SUBTRACT, KEY_KP_ADD = 32, 45, 61, 259, 333, 334
KEYS_HELP = "keys: space pause/resume, + / - speed x2 / /2, backspace restart; close the window to quit"


def add_arguments(p):
    p.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="a folder written by `auv-track run` to replay")
    add_scenario_arguments(p, plant=False)
    p.add_argument(
        "--seconds", type=float, default=None, metavar="S", help="close the viewer by itself after S wall-clock seconds"
    )
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per wall second (default 1)")
    p.add_argument("--trail-step", type=float, default=0.2, metavar="S", help="time between trail points (s)")


def has_display() -> bool:
    import os

    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _check(args):
    for name, value in (("--speed", args.speed), ("--trail-step", args.trail_step)):
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(name, value, "a finite number > 0")
    if args.seconds is not None and not (math.isfinite(args.seconds) and args.seconds > 0):
        raise ScenarioError("--seconds", args.seconds, "a finite number of seconds > 0")
    if args.run_dir is not None:
        if args.scenario or args.overrides:
            raise ScenarioError("RUN_DIR", args.run_dir, "either RUN_DIR or --scenario/--set, not both")
        d = Path(args.run_dir)
        if not (d / "results.npz").is_file() or not (d / "scenario.toml").is_file():
            raise ScenarioError(
                "RUN_DIR", args.run_dir, "a folder written by `auv-track run` (results.npz, scenario.toml)"
            )
    if not has_display():
        raise ScenarioError(
            "DISPLAY",
            None,
            "a display for MuJoCo's viewer (neither DISPLAY nor WAYLAND_DISPLAY "
            "is set); headless, use `auv-track render` or "
            "`xvfb-run auv-track view ...`",
        )


class Overlay:
    """Path, trail, target and line of sight as decor geoms of the viewer's user scene."""

    def __init__(self, mujoco, pose, path_ned):
        from ...io.render import _RGBA_LOS, _RGBA_PATH, _RGBA_TARGET, _RGBA_TRAIL

        self.mujoco, self.pose = mujoco, pose
        idx = np.linspace(0, len(path_ned) - 1, min(PATH_POINTS + 1, len(path_ned))).round().astype(int)
        self.path = pose.world(np.asarray(path_ned)[idx])
        self.rgba = {"path": _RGBA_PATH, "trail": _RGBA_TRAIL, "target": _RGBA_TARGET, "los": _RGBA_LOS}

    def _line(self, scn, a, b, width, rgba):
        m = self.mujoco
        if scn.ngeom >= scn.maxgeom:
            return
        g = scn.geoms[scn.ngeom]
        m.mjv_initGeom(g, m.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
        m.mjv_connector(g, m.mjtGeom.mjGEOM_LINE, width, a, b)
        g.category = m.mjtCatBit.mjCAT_DECOR
        scn.ngeom += 1

    def draw(self, scn, vehicle_ned, trail_ned, target_ned):
        m = self.mujoco
        scn.ngeom = 0
        for a, b in zip(self.path[:-1], self.path[1:]):
            self._line(scn, a, b, 3.0, self.rgba["path"])
        trail = self.pose.world(np.vstack([trail_ned, [vehicle_ned]])) if len(trail_ned) else None
        if trail is not None:
            for a, b in zip(trail[:-1], trail[1:]):
                self._line(scn, a, b, 2.5, self.rgba["trail"])
        vehicle, target = self.pose.world(np.array([vehicle_ned, target_ned]))
        if scn.ngeom < scn.maxgeom:
            g = scn.geoms[scn.ngeom]
            m.mjv_initGeom(
                g, m.mjtGeom.mjGEOM_SPHERE, np.array([0.07, 0.07, 0.07]), target, np.eye(3).ravel(), self.rgba["target"]
            )
            g.category = m.mjtCatBit.mjCAT_DECOR
            scn.ngeom += 1
        self._line(scn, vehicle, target, 1.5, self.rgba["los"])


class Replay:
    """A saved run: the pose of the logged sample nearest the simulated time."""

    def __init__(self, results, model, data, pose, trail_step):
        self.results, self.model, self.data, self.pose = results, model, data, pose
        eta = results["eta"]
        ok = np.all(np.isfinite(eta), axis=1)
        self.n = int(np.argmin(ok)) if not ok.all() else len(eta)
        if self.n == 0:
            raise ScenarioError("RUN_DIR", "results", "a run with at least one finite sample of eta")
        self.time = results.time[: self.n]
        self.eta = eta[: self.n]
        self.target = results["target"][: self.n]
        dt = float(self.time[1] - self.time[0]) if self.n > 1 else 1.0
        self.trail_every = max(1, int(round(trail_step / dt)))
        self.end = float(self.time[-1])
        self.path = results["reference"][: self.n]
        self.t = 0.0

    def restart(self):
        self.t = 0.0

    def advance(self, dt_sim, deadline):
        self.t = min(self.t + dt_sim, self.end)

    def state(self):
        import mujoco

        k = min(int(np.searchsorted(self.time, self.t, side="right")) - 1, self.n - 1)
        k = max(k, 0)
        self.pose.set_qpos(self.model, self.data.qpos, self.eta[k])
        # the body poses and the subtree centres of mass: the tracking camera follows subtree_com, which
        # mj_kinematics alone leaves where it was (the replay showed a frozen, empty scene)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        return self.eta[k][:3], self.eta[: k + 1 : self.trail_every, :3], self.target[k]

    @property
    def finished(self):
        return self.t >= self.end

    failure = None


class Live:
    """The closed loop running in MuJoCo as the control callback (``auv_mujoco.engine.mjcb``)."""

    def __init__(self, scenario, model, data, trail_step):
        from ...engine import mjcb

        self.scenario, self.model, self.data = scenario, model, data
        self.mjcb = mjcb
        self.control = mjcb.ControlCallback(scenario, model, data).install()
        self.end = scenario.simulation.duration
        self.trail_every = max(1, int(round(trail_step / scenario.simulation.dt)))
        times = np.linspace(0.0, self.end, 2 * PATH_POINTS + 1)
        self.path = scenario.reference.positions(times)
        self.t = 0.0
        self.restart()

    def restart(self):
        import mujoco

        from ...components.plants.mujoco_plant import qpos_qvel_from_eta_nu

        mujoco.mj_resetData(self.model, self.data)
        qpos, qvel = qpos_qvel_from_eta_nu(self.scenario.initial.eta, self.scenario.initial.nu)
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        mujoco.mj_forward(self.model, self.data)
        self.control.reset()
        self.t = 0.0

    def advance(self, dt_sim, deadline):
        import mujoco

        target = min(self.t + dt_sim, self.end)
        while self.data.time < target - 0.5 * self.model.opt.timestep and self.control.failure is None:
            mujoco.mj_step(self.model, self.data)
            if time.perf_counter() > deadline:  # the machine is slower than the speed asked: fall behind
                break
        self.t = float(self.data.time)

    def state(self):
        log = self.control.log
        if not log:
            eta = self.scenario.initial.eta
            return np.array(eta[:3]), np.zeros((0, 3)), np.array(self.scenario.reference.sample(0.0).p)
        trail = np.array([row[1][:3] for row in log[:: self.trail_every]])
        t, eta = log[-1][0], log[-1][1]
        return np.array(eta[:3]), trail, np.array(self.scenario.reference.sample(t).p)

    @property
    def finished(self):
        return self.t >= self.end - 0.5 * self.model.opt.timestep or self.control.failure is not None

    @property
    def failure(self):
        return self.control.failure

    def close(self):
        self.control.uninstall()


def display_problem() -> str | None:
    """None if GLFW can open a window on the display, else why not.  Asked before the viewer starts: its
    thread ends the whole process with exit 1 ("could not initialize GLFW") where the display is dead."""
    import warnings

    try:
        import glfw
    except ImportError as err:  # pragma: no cover - mujoco depends on glfw
        return f"the glfw package is missing ({err})"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ok = glfw.init()
    if ok:
        glfw.terminate()
        return None
    return "; ".join(str(w.message) for w in caught) or "glfw.init() failed"


def main(args) -> int:
    _check(args)  # before anything is loaded or simulated
    problem = display_problem()
    if problem is not None:
        print(
            f"auv-track view: no window can be opened on this display ({problem}); check DISPLAY, or use "
            "`auv-track render` (headless) or `xvfb-run auv-track view ...`",
            file=sys.stderr,
        )
        return EXIT_NO_GL
    import mujoco
    from mujoco import viewer as mujoco_viewer

    from ...components.plants.mujoco_plant import load_model
    from ...io.render import ned_to_world_map

    if args.run_dir is not None:
        from ...engine.results import Results

        try:
            results = Results.load(args.run_dir)
        except (OSError, ValueError, KeyError) as err:
            raise ScenarioError(
                "RUN_DIR", args.run_dir, f"a readable run folder ({type(err).__name__}: {err})"
            ) from None
        model = load_model(None)
        data = mujoco.MjData(model)
        pose = ned_to_world_map(model)
        source: Replay | Live = Replay(results, model, data, pose, args.trail_step)
        label = f"replaying {args.run_dir}"
    else:
        scenario = scenario_from_args(args)
        model = load_model(scenario)
        data = mujoco.MjData(model)
        pose = ned_to_world_map(model)
        source = Live(scenario, model, data, args.trail_step)
        label = f"running {scenario.source} live (MuJoCo plant)"
    overlay = Overlay(mujoco, pose, source.path)
    keys: list[int] = []
    speed, paused = float(args.speed), False
    print(f"auv-track view: {label}, {source.end:g} s at {speed:g}x; {KEYS_HELP}", file=sys.stderr)
    viewer = mujoco_viewer.launch_passive(
        model, data, key_callback=keys.append, show_left_ui=False, show_right_ui=False
    )
    try:
        with viewer.lock():
            viewer.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            viewer.cam.trackbodyid = pose.body
            viewer.cam.distance = 4.0
            viewer.cam.elevation = -20.0
        start = last = time.perf_counter()
        told_end = False
        while viewer.is_running():
            now = time.perf_counter()
            if args.seconds is not None and now - start >= args.seconds:
                break
            while keys:
                key = keys.pop(0)
                if key == KEY_SPACE:
                    paused = not paused
                elif key in (KEY_EQUAL, KEY_KP_ADD):
                    speed *= 2.0
                elif key in (KEY_MINUS, KEY_KP_SUBTRACT):
                    speed *= 0.5
                elif key == KEY_BACKSPACE:
                    with viewer.lock():
                        source.restart()
                    told_end = False
            if not paused and not source.finished:
                with viewer.lock():
                    source.advance((now - last) * speed, now + LIVE_BUDGET_S)
            last = now
            with viewer.lock():
                vehicle, trail, target = source.state()
                overlay.draw(viewer.user_scn, vehicle, trail, target)
            viewer.sync()
            if source.finished and not told_end:
                told_end = True
                if source.failure is not None:
                    f = source.failure
                    print(
                        f"auv-track view: the run stopped at t = {f['time']:.3f} s, channel {f['channel']}: "
                        f"{f['reason']}",
                        file=sys.stderr,
                    )
                else:
                    print(f"auv-track view: reached t = {source.end:g} s (backspace: again)", file=sys.stderr)
            time.sleep(max(0.0, FRAME_S - (time.perf_counter() - now)))
    finally:
        viewer.close()
        # The viewer's own thread must have destroyed its window before the interpreter
        # exits (GLFW crashes at exit otherwise); the handle does not expose the thread.
        import threading

        for thread in threading.enumerate():
            if "_launch_internal" in thread.name:
                thread.join(timeout=10.0)
        if isinstance(source, Live):
            source.close()
    return EXIT_RUN_FAILED if source.failure is not None else EXIT_OK
