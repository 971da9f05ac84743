"""Headless rendering: frames show the vehicle where the camera should see it,
the MP4 decodes with the expected frame count and size, and a missing GL
backend gives one clear error.

Rendering runs in subprocesses: MuJoCo fixes its GL backend when it is first
imported, and other test modules import mujoco (without MUJOCO_GL) before
this one runs.  The checks of what a frame shows are made here, in the
parent, from MuJoCo's kinematics (no GL) and a pinhole projection written
out below -- independent of the renderer's own code.

Rendering tests skip, with the probe's error as the reason, only where
neither EGL nor OSMesa can make a GL context.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from auv_mujoco.io.render import GL_BACKENDS, default_scene_path, frame_times, probe_gl_backend, sample_indices

# A stand-in vehicle scene (same joints, frames and camera names as
# models/auv/scene.xml), used only where that file is not installed.
STANDIN_SCENE = """
<mujoco model="auv stand-in">
  <worldbody>
    <light pos="0 0 5" dir="0 0 -1"/>
    <geom name="seabed" type="plane" pos="0 0 -20" size="60 60 0.1" rgba="0.5 0.45 0.35 1"/>
    <camera name="overview" pos="5 -30 -5" xyaxes="1 0 0 0 5 21.5" fovy="45"/>
    <body name="auv">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 -1 0"/>
      <joint name="z" type="slide" axis="0 0 -1"/>
      <joint name="yaw" type="hinge" axis="0 0 -1"/>
      <joint name="pitch" type="hinge" axis="0 -1 0"/>
      <geom name="hull" type="ellipsoid" size="0.6 0.0763 0.0763" rgba="0.98 0.78 0.05 1"/>
      <geom name="fin" type="box" pos="-0.48 0 0.09" size="0.06 0.003 0.07" rgba="0.1 0.1 0.12 1"/>
      <camera name="chase" pos="-2.2 0 0.5" xyaxes="0 -1 0 0.2 0 0.98" fovy="50"/>
    </body>
  </worldbody>
</mujoco>
"""


def _gl_reason():
    if os.environ.get("MUJOCO_GL"):
        err = probe_gl_backend(os.environ["MUJOCO_GL"])
        return None if err is None else f"MUJOCO_GL={os.environ['MUJOCO_GL']}: {err}"
    errors = []
    for name in GL_BACKENDS:
        err = probe_gl_backend(name)
        if err is None:
            return None
        errors.append(f"{name}: {err}")
    return "no headless GL backend (" + "; ".join(errors) + ")"


_REASON = _gl_reason()
needs_gl = pytest.mark.skipif(_REASON is not None, reason=str(_REASON))


@pytest.fixture(scope="module")
def scene_path(tmp_path_factory):
    path = default_scene_path()
    if path.is_file():
        return path
    p = tmp_path_factory.mktemp("standin") / "scene.xml"
    p.write_text(STANDIN_SCENE)
    return p


def _run(script, *args, env=None, timeout=240):
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(script), *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
    )
    return proc


# ---------------------------------------------------------------- frames
FRAMES_SCRIPT = """
import json, sys, numpy as np
from auv_mujoco.io.render import RenderOptions, RunRenderer, demo_results, default_scene_path
import os
scene, out = sys.argv[1], sys.argv[2]
results = demo_results(3.0, dt=0.01)
k = 250                                           # t = 2.5 s
record = {}
for camera in ("chase", "overview"):
    opts = RenderOptions.from_dict({"camera": camera, "width": 320, "height": 240, "panel": False,
                                    "trail": False, "framing": "model"})
    rr = RunRenderer(results, opts, scene)
    import mujoco
    m = rr.model
    with_vehicle = rr.frame_at(k).copy()
    cid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    record[camera] = {"fovy": float(m.cam_fovy[cid]), "body_pos": rr.data.xpos[rr.pose.body].tolist(),
                      "size": list(with_vehicle.shape)}
    # model constants (no pose): the test places them itself from eta
    body = rr.pose.body
    record[camera]["on_vehicle"] = bool(m.cam_bodyid[cid] == body)
    record[camera]["cam_local"] = [m.cam_pos[cid].tolist(), m.cam_quat[cid].tolist()]
    record[camera]["body_pos0"] = m.body_pos[body].tolist()
    record[camera]["geoms"] = [[m.geom_pos[g].tolist(), m.geom_quat[g].tolist(), m.geom_aabb[g].tolist()]
                               for g in np.nonzero(m.geom_bodyid == body)[0]]
    # the same frame with the vehicle's geoms moved to a hidden group
    m.geom_group[m.geom_bodyid == body] = 5
    without = rr.frame_at(k).copy()
    np.save(f"{out}/{camera}_with.npy", with_vehicle)
    np.save(f"{out}/{camera}_without.npy", without)
    rr.close()
record["eta"] = results["eta"][k].tolist()
record["gl"] = os.environ.get("MUJOCO_GL")  # set by the renderer's backend choice
json.dump(record, open(f"{out}/record.json", "w"))
"""


def _project(p, cam_pos, cam_mat, fovy_deg, width, height):
    """Pinhole projection of world point p for a MuJoCo camera (looks along -z
    of its frame, x right, y up; fovy is the vertical field of view)."""
    R = np.asarray(cam_mat).reshape(3, 3)
    c = R.T @ (np.asarray(p) - np.asarray(cam_pos))
    f = 0.5 * height / math.tan(math.radians(fovy_deg) / 2.0)
    return 0.5 * width + f * c[0] / -c[2], 0.5 * height - f * c[1] / -c[2], -c[2]


def _quat(q):
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _expected_pose(eta, body_pos0):
    """The vehicle's world pose from the logged eta and the documented frames
    (models/auv/README.md): world x north, y west, z up; yaw psi about the
    downward vertical, then pitch theta about the starboard axis (-y body)."""
    x, y, z, theta, psi = eta
    cz, sz = math.cos(-psi), math.sin(-psi)
    cy, sy = math.cos(-theta), math.sin(-theta)
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    return np.asarray(body_pos0) + np.array([x, -y, -z]), Rz @ Ry


def _expected_view(record, camera):
    """Camera pose, vehicle origin and vehicle box corners in world, from eta."""
    rec = record[camera]
    pos, R = _expected_pose(record["eta"], rec["body_pos0"])
    cpos, cquat = rec["cam_local"]
    if rec["on_vehicle"]:
        cam_pos, cam_mat = pos + R @ np.asarray(cpos), R @ _quat(cquat)
    else:
        cam_pos, cam_mat = np.asarray(cpos), _quat(cquat)
    corners = []
    for gpos, gquat, aabb in rec["geoms"]:
        Rg = R @ _quat(gquat)
        gp = pos + R @ np.asarray(gpos)
        c, half = np.asarray(aabb[:3]), np.asarray(aabb[3:])
        for s in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T:
            corners.append(gp + Rg @ (c + half * s))
    return cam_pos, cam_mat, pos, corners


@pytest.fixture(scope="module")
def frames(tmp_path_factory, scene_path):
    if _REASON is not None:
        pytest.skip(_REASON)
    out = tmp_path_factory.mktemp("frames")
    env = (
        {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
        if not os.environ.get("MUJOCO_GL")
        else None
    )
    proc = _run(FRAMES_SCRIPT, scene_path, out, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    record = json.loads((out / "record.json").read_text())
    imgs = {f"{c}_{w}": np.load(out / f"{c}_{w}.npy") for c in ("chase", "overview") for w in ("with", "without")}
    return record, imgs


def _renders_with(backend: str) -> bool:
    code = (
        'import mujoco; m = mujoco.MjModel.from_xml_string(\'<mujoco><worldbody><geom size="1"/>'
        "</worldbody></mujoco>'); r = mujoco.Renderer(m, 16, 16); d = mujoco.MjData(m); "
        "r.update_scene(d); assert r.render().shape == (16, 16, 3)"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    env["MUJOCO_GL"] = backend
    try:
        return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, timeout=120).returncode == 0
    except subprocess.TimeoutExpired:
        return False


@needs_gl
def test_default_backend_is_egl_then_osmesa(frames):
    record, _ = frames
    if os.environ.get("MUJOCO_GL"):
        assert record["gl"] == os.environ["MUJOCO_GL"]  # a user's choice is kept
    else:
        # the first backend of GL_BACKENDS that can render here is the one chosen; "can render" is
        # found out here, independently of the package's probe: a 16x16 frame in a fresh process
        first_ok = next(b for b in GL_BACKENDS if _renders_with(b))
        assert record["gl"] == first_ok


@needs_gl
@pytest.mark.parametrize("camera", ["chase", "overview"])
def test_frame_not_blank(frames, camera):
    _, imgs = frames
    img = imgs[f"{camera}_with"]
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    # a blank (cleared, unlit) frame has one colour; a scene with sky, seabed
    # and fog has a spread of intensities well above 8-bit noise
    assert img.reshape(-1, 3).std(axis=0).max() > 5.0
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50


@needs_gl
@pytest.mark.parametrize("camera", ["chase", "overview"])
def test_vehicle_where_the_camera_should_see_it(frames, camera):
    record, imgs = frames
    rec = record[camera]
    h, w = rec["size"][:2]
    diff = np.abs(imgs[f"{camera}_with"].astype(int) - imgs[f"{camera}_without"].astype(int)).sum(axis=2)
    mask = diff > 30  # well above the encoder-free 8-bit noise (0 here: same GL state twice)
    assert mask.sum() >= 10, "the vehicle changed fewer than 10 pixels"
    cam_pos, cam_mat, body_pos, corners = _expected_view(record, camera)
    u, v, depth = _project(body_pos, cam_pos, cam_mat, rec["fovy"], w, h)
    assert depth > 0, "the vehicle is behind the camera"
    # the renderer's own kinematics agree with the pose computed here from eta
    np.testing.assert_allclose(rec["body_pos"], body_pos, atol=1e-9)
    # the changed pixels lie inside the projection of the vehicle's geom
    # bounding boxes (a box holds its geom; tolerance 2 px of edge blur)
    pc = np.array([_project(c, cam_pos, cam_mat, rec["fovy"], w, h)[:2] for c in corners])
    lo, hi = pc.min(axis=0) - 2.0, pc.max(axis=0) + 2.0
    ys, xs = np.nonzero(mask)
    assert xs.min() >= lo[0] and xs.max() <= hi[0], (xs.min(), xs.max(), lo[0], hi[0])
    assert ys.min() >= lo[1] and ys.max() <= hi[1], (ys.min(), ys.max(), lo[1], hi[1])
    # and the vehicle's origin (its centre of gravity) projects among them
    assert xs.min() - 2 <= u <= xs.max() + 2 and ys.min() - 2 <= v <= ys.max() + 2, (u, v)
    # the drawn vehicle fills a fair share of its projected box (not a stray speck)
    box_area = max((hi[0] - lo[0]) * (hi[1] - lo[1]), 1.0)
    assert mask.sum() > 0.05 * box_area


@needs_gl
def test_vehicle_colour_at_its_projected_position(frames):
    record, imgs = frames
    rec = record["chase"]
    h, w = rec["size"][:2]
    cam_pos, cam_mat, body_pos, _ = _expected_view(record, "chase")
    u, v, _ = _project(body_pos, cam_pos, cam_mat, rec["fovy"], w, h)
    img = imgs["chase_with"].astype(float)
    patch = img[int(round(v)) - 2 : int(round(v)) + 3, int(round(u)) - 2 : int(round(u)) + 3].reshape(-1, 3)
    # the hull is yellow (0.98, 0.78, 0.05); water and fog are blue: at the
    # projected centre red and green must beat blue by a wide margin
    r, g, b = np.median(patch, axis=0)
    assert r > b + 60 and g > b + 40, (r, g, b)


# ---------------------------------------------------------------- video
VIDEO_SCRIPT = """
import sys, json
from auv_mujoco.io.render import RenderOptions, demo_results, render_video
scene, out, fail = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
results = demo_results(1.0, dt=0.001, fail_at=0.5 if fail else None)
opts = RenderOptions.from_dict({"width": 160, "height": 120, "fps": 12})
info = render_video(results, out, opts, scene)
print(json.dumps(info))
"""


@needs_gl
@pytest.mark.parametrize("fail", [False, True])
def test_mp4_decodes_with_expected_frames(tmp_path, scene_path, fail):
    import imageio_ffmpeg

    out = tmp_path / "run.mp4"
    proc = _run(VIDEO_SCRIPT, scene_path, out, int(fail))
    assert proc.returncode == 0, proc.stderr[-3000:]
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    n = sum(1 for _ in reader)
    assert tuple(meta["size"]) == (160, 120)
    # frames at t = i/12 for i with t < run span, plus 1 s held after a failure:
    # span 1.0 s -> 12 frames; a failure at 0.5 s -> 6 frames + 12 held
    expected = 6 + 12 if fail else 12
    assert n == expected


def test_frame_times_and_nearest_samples():
    from auv_mujoco.io.render import demo_results

    r = demo_results(40.0, dt=0.001)
    times = frame_times(r, 30.0)
    assert len(times) == 1200  # the paper's 40 s run at 30 fps (issue 6)
    idx = sample_indices(r, times)
    # nearest sample: within half a sampling period of each frame time
    assert np.max(np.abs(r.time[idx] - times)) <= 0.0005 + 1e-12


def test_ned_to_world_map_matches_the_documented_frames(scene_path):
    """World x north, y west, z up: NED (x, y, z) maps to (x, -y, -z)."""
    import mujoco

    from auv_mujoco.io.render import ned_to_world_map

    model = mujoco.MjModel.from_xml_path(str(scene_path))
    pose = ned_to_world_map(model)
    np.testing.assert_allclose(pose.A, np.diag([1.0, -1.0, -1.0]), atol=1e-12)  # slides are exact
    data = mujoco.MjData(model)
    ned = np.array([1.5, 9.5, 9.5])
    data.qpos[[pose.qpos_x, pose.qpos_y, pose.qpos_z]] = ned
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.xpos[pose.body], pose.world(ned[None])[0], atol=1e-12)


def test_missing_backend_error_names_what_to_install(tmp_path):
    """With a backend that cannot start, the CLI exits 4 with one message naming the packages."""
    broken = next((b for b in GL_BACKENDS if probe_gl_backend(b) is not None), None)
    if broken is None:
        pytest.skip("every GL backend works here: no broken backend to point MUJOCO_GL at")
    run = tmp_path / "run"
    from auv_mujoco.io.render import demo_results

    demo_results(0.1, dt=0.01).save(run)
    env = dict(os.environ, MUJOCO_GL=broken)
    env.pop("PYOPENGL_PLATFORM", None)
    proc = subprocess.run(
        [sys.executable, "-m", "auv_mujoco.cli", "render", str(run), "--out", str(tmp_path / "x.mp4"), "--no-progress"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 4, proc.stderr
    assert "apt-get install" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "x.mp4").exists()


def test_bad_run_dir_is_bad_input(tmp_path):
    from auv_mujoco.cli.main import main

    assert main(["render", str(tmp_path / "nothing"), "--out", str(tmp_path / "x.mp4")]) == 2


def test_panel_reveals_only_the_past():
    """The strip charts show the error up to the frame's time and nothing after
    it (no GL: the panel is numpy and matplotlib)."""
    from auv_mujoco.io.render import demo_results
    from auv_mujoco.io.render_overlay import ERROR_RGB, Panel

    r = demo_results(4.0, dt=0.01)
    panel = Panel(r, 480, 144)
    orange = np.array([int(ERROR_RGB[i : i + 2], 16) for i in (1, 3, 5)])
    k = 200  # t = 2.0 s: half of the 4 s axis
    frame = np.zeros((144, 480, 3), np.uint8)
    panel.draw(frame, k, 0)
    for g in panel.geometry:
        cursor = g["a"] * r.time[k] + g["b"]
        chart = frame[g["top"] : g["bottom"], g["x0"] : g["x1"]]
        near = np.abs(chart.astype(int) - orange).sum(axis=2) < 60  # the error curve's colour (antialiased)
        cols = g["x0"] + np.nonzero(near.any(axis=0))[0]
        assert len(cols) > 0 and cols.min() < cursor - 20  # the past is drawn...
        assert cols.max() <= cursor + 2  # ...and nothing beyond the cursor (2 px: line width)


def test_panel_without_bounds(tmp_path):
    """A run without a PPC bound (a baseline controller) still gets a panel."""
    from auv_mujoco.engine.results import Results, column_layout
    from auv_mujoco.io.render import demo_results
    from auv_mujoco.io.render_overlay import Panel

    r = demo_results(1.0, dt=0.01)
    layout = column_layout(("los",))
    log = np.zeros((r.samples, layout.width))
    for name in layout.names:
        log[:, layout.slice(name)] = r[name]
    panel = Panel(Results(log=log, layout=layout, scenario=r.scenario), 320, 96)
    assert np.isnan(panel.bound).all()
    np.testing.assert_array_equal(panel.delta, r["los"])  # falls back to the LOS errors
    frame = np.zeros((96, 320, 3), np.uint8)
    panel.draw(frame, 50, 0)
    assert frame.std() > 5.0
