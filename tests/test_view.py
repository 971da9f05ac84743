"""``auv-track view``: the overlay it draws, bad input without a display, and
a replay and a live run under a virtual X display (Debian's xvfb) that close
by themselves (--seconds) with a clean exit."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest


def test_overlay_draws_path_trail_target_and_line_of_sight():
    import mujoco

    from auv_mujoco.cli.commands.view import PATH_POINTS, Overlay
    from auv_mujoco.components.plants.mujoco_plant import load_model
    from auv_mujoco.io.render import ned_to_world_map

    model = load_model(None)
    pose = ned_to_world_map(model)
    path = np.column_stack([np.linspace(0, 10, 1000), np.zeros(1000), np.full(1000, 2.0)])
    overlay = Overlay(mujoco, pose, path)
    scn = mujoco.MjvScene(model, 2000)
    trail = np.array([[0.0, 0.0, 1.0], [0.5, 0.0, 1.0], [1.0, 0.0, 1.0]])
    vehicle, target = np.array([1.2, 0.0, 1.0]), np.array([3.0, 0.0, 2.0])
    overlay.draw(scn, vehicle, trail, target)
    geoms = [scn.geoms[i] for i in range(scn.ngeom)]
    assert len(geoms) == PATH_POINTS + len(trail) + 2  # path segments, trail to the vehicle, target, LOS line
    spheres = [g for g in geoms if g.type == mujoco.mjtGeom.mjGEOM_SPHERE]
    assert len(spheres) == 1
    np.testing.assert_allclose(spheres[0].pos, pose.world(target[None])[0], atol=1e-12)
    lines = [g for g in geoms if g.type == mujoco.mjtGeom.mjGEOM_LINE]
    # the last line joins the vehicle to the target (mjv_connector: pos is the start point)
    np.testing.assert_allclose(lines[-1].pos, pose.world(vehicle[None])[0], atol=1e-9)
    overlay.draw(scn, vehicle, trail[:1], target)  # redrawn from scratch each frame
    assert scn.ngeom == PATH_POINTS + 1 + 2


def test_without_a_display_it_is_bad_input(run_cli, tmp_path):
    env_display = {k: os.environ.pop(k) for k in ("DISPLAY", "WAYLAND_DISPLAY") if k in os.environ}
    try:
        proc = run_cli("view", "--set", "simulation.duration=1", timeout=300)
    finally:
        os.environ.update(env_display)
    assert proc.returncode == 2
    assert "display" in proc.stderr and "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def xvfb():
    binary = shutil.which("Xvfb")
    if binary is None:
        pytest.skip("Xvfb is not installed (Debian package xvfb; ./test installs it)")
    read, write = os.pipe()
    proc = subprocess.Popen(
        [binary, "-displayfd", str(write), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        pass_fds=(write,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write)
    with os.fdopen(read) as fh:
        number = fh.readline().strip()
    assert number, "Xvfb did not report a display"
    yield f":{number}"
    proc.terminate()
    proc.wait(timeout=20)


def _view(display, cwd, *args):
    env = dict(os.environ, DISPLAY=display, MUJOCO_GL="egl", PYTHONWARNINGS="ignore")
    env.pop("WAYLAND_DISPLAY", None)
    return subprocess.run(
        check=False,
        args=[sys.executable, "-m", "auv_mujoco.cli", "view", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )


def test_replay_and_live_under_xvfb(xvfb, run_cli, tmp_path):
    assert run_cli("run", "--set", "simulation.duration=2", "--out", "r", "--json", timeout=300).returncode == 0
    proc = _view(xvfb, tmp_path, "r", "--seconds", "3", "--speed", "2")
    assert proc.returncode == 0, proc.stderr
    assert "replaying r" in proc.stderr and "reached t = 2 s" in proc.stderr
    proc = _view(xvfb, tmp_path, "--set", "simulation.duration=1", "--seconds", "4", "--speed", "2")
    assert proc.returncode == 0, proc.stderr
    assert "live (MuJoCo plant)" in proc.stderr and "Traceback" not in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]  # the viewer writes nothing
    # a live run that fails says where, and exits 3 once the window has closed
    proc = _view(xvfb, tmp_path, "--scenario", "paper-literal", "--seconds", "3")
    assert proc.returncode == 3 and "the run stopped at t =" in proc.stderr, proc.stderr


REPLAY_FRAMES = """
import json, sys
import mujoco, numpy as np
from auv_mujoco.cli.commands.view import Replay
from auv_mujoco.components.plants.mujoco_plant import load_model
from auv_mujoco.io.render import demo_results, ned_to_world_map

results = demo_results(6.0, dt=0.01)
model = load_model(None)
data = mujoco.MjData(model)
pose = ned_to_world_map(model)
replay = Replay(results, model, data, pose, 0.5)
renderer = mujoco.Renderer(model, 120, 160)
cam = mujoco.MjvCamera()  # the viewer's camera: tracking the vehicle's body
cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
cam.trackbodyid, cam.distance, cam.elevation = pose.body, 4.0, -20.0
vehicle = {g for g in range(model.ngeom) if model.geom_bodyid[g] == pose.body}
frames, hits = [], []
for t in (1.0, 5.0):
    replay.t = t
    replay.state()
    renderer.update_scene(data, camera=cam)
    frames.append(renderer.render().astype(float))
    renderer.enable_segmentation_rendering()
    renderer.update_scene(data, camera=cam)
    seg = renderer.render()[..., 0]
    renderer.disable_segmentation_rendering()
    hits.append(int(np.isin(seg, list(vehicle)).sum()))
print(json.dumps({"diff": float(np.abs(frames[0] - frames[1]).mean()), "vehicle_pixels": hits,
                  "moved": float(np.linalg.norm(results["eta"][500, :3] - results["eta"][100, :3]))}))
"""


def test_replay_frames_follow_the_vehicle(tmp_path):
    # issue 30: the replay showed one frozen, empty frame (the tracking camera follows subtree_com, which
    # mj_kinematics alone does not update). Two frames 4 s apart of a moving vehicle differ, and the vehicle
    # is in both: its geoms cover pixels of the segmentation image.
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    proc = subprocess.run([sys.executable, "-c", REPLAY_FRAMES], capture_output=True, text=True, env=env, timeout=300)
    if proc.returncode != 0 and ("EGL" in proc.stderr or "OpenGL" in proc.stderr or "GLFW" in proc.stderr):
        pytest.skip(f"no GL backend for offscreen rendering: {proc.stderr.strip().splitlines()[-1]}")
    assert proc.returncode == 0, proc.stderr
    import json

    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["moved"] > 0.5  # the run does move: a frozen frame would be a bug, not a still vehicle
    assert out["diff"] > 1.0, out  # mean |difference| of 0-255 channels between the two frames
    assert min(out["vehicle_pixels"]) >= 50, out


def _read_xwd(path):
    """The RGB pixels of an XWD image (what Xvfb -fbdir keeps of its screen, updated as it draws)."""
    raw = Path(path).read_bytes()
    header = np.frombuffer(raw[:100], ">u4")
    header_size, width, height, bytes_per_line, ncolors = (int(header[i]) for i in (0, 4, 5, 12, 19))
    start = header_size + 12 * ncolors
    rows = np.frombuffer(raw[start : start + bytes_per_line * height], np.uint8).reshape(height, bytes_per_line)
    return rows[:, : 4 * width].reshape(height, width, 4)[..., [2, 1, 0]].astype(float)  # 32-bit BGRX


def _hull_pixels(frame):
    """Pixels of the vehicle's yellow hull (material hull_yellow, rgba 0.98 0.78 0.05, under the viewer's
    lights): nothing else in the scene is that saturated a yellow but the thin trail line."""
    r, g, b = frame[..., 0], frame[..., 1], frame[..., 2]
    return int(((r > 150) & (g > 110) & (b < 0.45 * g) & (r - b > 110)).sum())


def test_view_run_dir_shows_the_vehicle_moving(run_cli, tmp_path):
    """issue 30: `auv-track view RUN_DIR` showed a frozen, empty scene.  Under Xvfb (its screen kept as
    a file, -fbdir), two frames of the viewer's window 3 s apart differ and both show the hull."""
    binary = shutil.which("Xvfb")
    if binary is None:
        pytest.skip("Xvfb is not installed (Debian package xvfb; ./test --setup-only installs it)")
    assert run_cli("run", "--set", "simulation.duration=6", "--out", "r", "--json", timeout=300).returncode == 0
    fbdir = tmp_path / "fb"
    fbdir.mkdir()
    read, write = os.pipe()
    xvfb = subprocess.Popen(
        [binary, "-displayfd", str(write), "-screen", "0", "1024x768x24", "-nolisten", "tcp", "-fbdir", str(fbdir)],
        pass_fds=(write,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write)
    with os.fdopen(read) as fh:
        display = f":{fh.readline().strip()}"
    env = dict(os.environ, DISPLAY=display, MUJOCO_GL="egl", PYTHONWARNINGS="ignore")
    env.pop("WAYLAND_DISPLAY", None)
    # a quarter of real time: the 6 s run plays for 24 s, the vehicle moving all along
    view = subprocess.Popen(
        [sys.executable, "-m", "auv_mujoco.cli", "view", "r", "--seconds", "60", "--speed", "0.25"],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    frames = []
    try:
        deadline = time.monotonic() + 120
        shown = None
        while time.monotonic() < deadline and view.poll() is None and len(frames) < 2:
            frame = _read_xwd(fbdir / "Xvfb_screen0")
            if shown is None and frame.std() > 20:  # the window has drawn its first scene
                shown = time.monotonic()
            # skip the first 2 s (the window's first frames, before the replay's camera is set), then 3 s apart
            if shown is not None and time.monotonic() - shown >= 2 + 3 * len(frames):
                frames.append(frame)
            time.sleep(0.2)
    finally:
        view.terminate()
        try:
            _, stderr = view.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            view.kill()
            _, stderr = view.communicate()
        xvfb.terminate()
        xvfb.wait(timeout=20)
    assert len(frames) == 2, f"the viewer drew no scene within 120 s: {stderr[-2000:]}"
    assert "replaying r" in stderr and "Traceback" not in stderr, stderr
    difference = float(np.abs(frames[0] - frames[1]).mean())
    assert difference > 2.0, difference  # mean |difference| of the 0-255 channels over the screen
    hull = [_hull_pixels(f) for f in frames]
    assert min(hull) >= 1000, hull  # the hull covers thousands of pixels at the camera's 4 m; the trail ~100
