"""``auv-track view``: the overlay it draws, bad input without a display, and
a replay and a live run under a virtual X display (Debian's xvfb) that close
by themselves (--seconds) with a clean exit."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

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
