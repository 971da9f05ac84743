"""Headless videos of a run: the MJCF vehicle replayed along its saved trajectory.

A run is drawn from its :class:`~auv_mujoco.engine.results.Results` alone, whichever
plant produced it: each video frame sets the vehicle's joints to the logged
eta = (x, y, z, theta, psi) (NED, Section II of the paper, Eq. (4)) and calls
``mj_kinematics``; nothing is simulated.  The reference path p_h(t), the LOS
target point and the vehicle's trail are extra visual geoms written into the
``mjvScene`` (they are not part of the model), and a panel under the view(s)
plots the controlled errors delta = (rho_e - rho_d, theta_e, phi_e) inside
their bounds varpi (Eqs. (22)-(23)) with the trigger instants of (48)-(51).

Frames (default 640x480) are sampled at the video rate from the 1 kHz log
(the sample nearest each frame time) and streamed to ffmpeg (H.264 MP4
through imageio-ffmpeg) one at a time; no frame list is ever held.

Speed on a software renderer (Mesa llvmpipe through EGL): a shadow pass costs
about five times a plain frame, so shadows, reflections and multisampling are
options, off by default (see docs/rendering.md and benchmarks/bench_render.py).

Frames: the model's world is x north, y west, z up; the map from NED to world
is read from the model's slide joints (:func:`ned_to_world_map`), so the
drawn path and trail agree with the vehicle by construction.

GL backend: ``MUJOCO_GL`` must be chosen before ``mujoco`` is imported.
:func:`choose_gl_backend` keeps a user's choice, else tries ``egl`` then
``osmesa`` (each probed in a subprocess, since PyOpenGL fixes its platform
once per process) and raises :class:`GLBackendError` naming the packages to
install when neither works.
"""

from __future__ import annotations

import errno
import math
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..base.atomic import note, replacing
from ..base.errors import ScenarioError
from ..base.params import from_table, param

GL_BACKENDS = ("egl", "osmesa")
INSTALL_HINT = (
    "install Mesa's EGL (Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri) "
    "or OSMesa (apt-get install libosmesa6) and set MUJOCO_GL=egl or MUJOCO_GL=osmesa"
)
CAMERAS = ("chase", "overview", "both")
FRAMINGS = ("fit", "model", "free")


class GLBackendError(RuntimeError):
    """No headless OpenGL backend works on this machine."""


# ---------------------------------------------------------------- GL backend
_PROBE = "import mujoco\nctx = mujoco.GLContext(8, 8)\nctx.make_current()\nctx.free()\n"


def probe_gl_backend(name: str, timeout: float = 60.0) -> str | None:
    """None if ``MUJOCO_GL=name`` can make a GL context here, else the error text."""
    env = dict(os.environ, MUJOCO_GL=name)
    env.pop("PYOPENGL_PLATFORM", None)
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"{type(err).__name__}: {err}"
    if proc.returncode == 0:
        return None
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit code {proc.returncode}"


def choose_gl_backend() -> str:
    """Set ``MUJOCO_GL`` (default egl, fallback osmesa) and return it.

    A user's ``MUJOCO_GL`` is kept (and checked when the renderer starts).  If
    ``mujoco`` is already imported its backend is fixed: we then only check it.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        return chosen
    if "mujoco" in sys.modules:
        raise GLBackendError(
            "mujoco was imported before MUJOCO_GL was set, so it chose a windowed GL "
            "backend; set MUJOCO_GL=egl (or osmesa) in the environment, or import "
            "auv_mujoco.io.render and render before importing mujoco"
        )
    failures = []
    for name in GL_BACKENDS:
        error = probe_gl_backend(name)
        if error is None:
            os.environ["MUJOCO_GL"] = name
            return name
        failures.append(f"MUJOCO_GL={name}: {error}")
    raise GLBackendError("no headless OpenGL backend works (" + "; ".join(failures) + "); " + INSTALL_HINT)


def _import_mujoco():
    backend = choose_gl_backend()
    try:
        import mujoco
    except Exception as err:  # PyOpenGL fails at import when the backend's library is missing
        raise GLBackendError(
            f"importing mujoco with MUJOCO_GL={backend} failed ({type(err).__name__}: {err}); " + INSTALL_HINT
        ) from err
    return mujoco


# ---------------------------------------------------------------- options
MIN_PANEL_PX = 36  # render_overlay.Panel: 8-pt text (x 1.9) + 14 px of tick labels in 84 % of it


@dataclass(frozen=True)
class RenderOptions:
    width: int = param(640, kind="int", ge=16, le=4096, doc="frame width (px), even (H.264 4:2:0)")
    height: int = param(480, kind="int", ge=16, le=4096, doc="frame height (px), even")
    fps: float = param(30.0, gt=0, le=240, doc="video frames per second of simulated time")
    camera: str = param(
        "both", kind="str", choices=CAMERAS, doc="chase, overview, or both side by side (each half the width)"
    )
    framing: str = param(
        "fit",
        kind="str",
        choices=FRAMINGS,
        doc="fit: the model's chase camera and an overview computed to frame this run; "
        "model: the model's chase and overview cameras; free: computed chase and overview",
    )
    panel: bool = param(True, kind="bool", doc="the error/bound/trigger panel under the view")
    panel_fraction: float = param(0.3, gt=0.1, lt=0.7, doc="panel height / frame height")
    trail: bool = param(True, kind="bool", doc="draw the vehicle's trail")
    trail_step: float = param(0.2, gt=0, doc="time between trail points (s); each is a line geom")
    path_points: int = param(
        200,
        kind="int",
        ge=2,
        le=5000,
        doc="segments of the drawn reference path (~10 us of render time each per view on llvmpipe)",
    )
    fog: bool = param(True, kind="bool", doc="underwater fog")
    visibility: float = param(
        None, gt=0, doc="distance (m) at which the fog hides everything (default: the scene's own fog)"
    )
    shadows: bool = param(False, kind="bool", doc="shadow pass (about 5x the cost of a frame on llvmpipe)")
    reflections: bool = param(False, kind="bool", doc="reflective seabed")
    multisample: int = param(0, kind="int", ge=0, le=16, doc="MSAA samples (0: off)")
    crf: int = param(23, kind="int", ge=0, le=51, doc="H.264 constant rate factor (lower: better, bigger)")
    preset: str = param(
        "veryfast",
        kind="str",
        choices=("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow"),
        doc="x264 preset",
    )
    hold_failure: float = param(1.0, ge=0, doc="seconds the last frame of a failed run is held")

    def check(self, prefix):
        for name in ("width", "height"):
            if getattr(self, name) % 2:
                raise ScenarioError(f"{prefix}.{name}", getattr(self, name), "an even number (H.264 4:2:0)")
        # the panel's plots need room for their text and tick labels (render_overlay.Panel: below
        # MIN_PANEL_PX matplotlib was handed a negative axes height, a traceback)
        if self.panel and int(round(self.height * self.panel_fraction)) // 2 * 2 < MIN_PANEL_PX:
            least = math.ceil(MIN_PANEL_PX / self.panel_fraction / 2) * 2
            raise ScenarioError(
                f"{prefix}.height",
                self.height,
                f"at least {least} px with the panel (its {self.panel_fraction:g} of the frame must be "
                f"{MIN_PANEL_PX} px or more), or no panel (--no-panel)",
            )

    @classmethod
    def from_dict(cls, table: dict | None = None) -> "RenderOptions":
        return from_table(cls, {k: v for k, v in (table or {}).items() if v is not None}, "render")


# ---------------------------------------------------------------- model
def default_scene_path(vehicle_model: str | None = None) -> Path:
    """The package's scene of the vehicle (models/auv, or models/remus100 for REMUS 100)."""
    folder = "remus100" if vehicle_model == "remus100" else "auv"
    return Path(str(resources.files("auv_mujoco.models") / folder / "scene.xml"))


def check_mjcf(path: Path) -> None:
    """An XML file whose root is <mujoco>, checked before MuJoCo reads it.

    MuJoCo's own parser answers any other file with a raw error and writes
    MUJOCO_LOG.TXT into the working directory (outside --out).
    """
    import xml.etree.ElementTree as ET

    if path.suffix.lower() != ".xml":
        raise ScenarioError("--model", str(path), "an MJCF scene file ending in .xml")
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError, UnicodeDecodeError) as err:
        raise ScenarioError("--model", str(path), f"a well-formed MJCF (XML) file ({err})") from None
    if root.tag != "mujoco":
        raise ScenarioError("--model", str(path), f"an MJCF file whose root element is <mujoco> (it is <{root.tag}>)")


def _find_plane(spec, mujoco):
    return any(g.type == mujoco.mjtGeom.mjGEOM_PLANE for g in spec.geoms)


def load_scene(
    path=None, options: RenderOptions | None = None, seabed_depth: float = 15.0, width: int = 640, height: int = 480
):
    """Compile the MJCF scene for the video.

    The scene's own ambience (skybox, seabed, fog, lights) is kept; what it
    lacks is added: a deep-water gradient skybox, a sandy seabed below the
    run, and fog (``options.visibility`` overrides the scene's fog).  The
    offscreen buffer is widened to the view size; multisampling is set from
    the options (MuJoCo's default of 4 samples costs ~40% on llvmpipe).
    """
    mujoco = _import_mujoco()
    options = options or RenderOptions()
    path = Path(path) if path is not None else default_scene_path()
    if not path.is_file():
        raise ScenarioError(
            "render.model",
            str(path),
            "an MJCF scene file (the vehicle scene is models/auv/scene.xml; pass --model FILE)",
        )
    check_mjcf(path)
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as err:  # MuJoCo's parser: a schema-invalid MJCF
        raise ScenarioError("--model", str(path), f"a valid MJCF scene (MuJoCo: {str(err).strip()})") from None
    if not any(t.type == mujoco.mjtTexture.mjTEXTURE_SKYBOX for t in spec.textures):
        spec.add_texture(
            name="_render_water",
            type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
            rgb1=[0.1, 0.38, 0.55],
            rgb2=[0.0, 0.03, 0.08],
            width=64,
            height=64,
        )
        spec.visual.rgba.fog = [0.05, 0.22, 0.38, 1.0]
        spec.visual.rgba.haze = [0.1, 0.35, 0.55, 1.0]
    if not _find_plane(spec, mujoco):
        spec.add_texture(
            name="_render_sand",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
            rgb1=[0.62, 0.56, 0.42],
            rgb2=[0.55, 0.5, 0.38],
            width=64,
            height=64,
        )
        mat = spec.add_material(name="_render_sand")
        mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "_render_sand"
        mat.texrepeat = [20, 20]
        spec.worldbody.add_geom(
            name="_render_seabed",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            pos=[0.0, 0.0, -seabed_depth],
            size=[60.0, 60.0, 0.1],
            material="_render_sand",
            contype=0,
            conaffinity=0,
        )
    spec.visual.global_.offwidth = max(int(spec.visual.global_.offwidth), width)
    spec.visual.global_.offheight = max(int(spec.visual.global_.offheight), height)
    spec.visual.quality.offsamples = options.multisample
    try:
        model = spec.compile()
    except ValueError as err:
        raise ScenarioError("--model", str(path), f"an MJCF scene that compiles (MuJoCo: {str(err).strip()})") from None
    _planes_as_boxes(model, mujoco)
    if options.visibility is not None:
        extent = max(float(model.stat.extent), 1e-6)
        # fogstart/fogend are in units of the model's extent (MuJoCo's mjVisual)
        model.vis.map.fogstart = 0.2 * options.visibility / extent
        model.vis.map.fogend = options.visibility / extent
        model.vis.map.zfar = max(float(model.vis.map.zfar), 1.5 * options.visibility / extent)
    return model


PLANE_AS_BOX_HALF_THICKNESS = 0.05  # m


def _planes_as_boxes(model, mujoco, infinite=100.0):
    """Draw every plane as a thin box with its top face where the plane was.

    MuJoCo's plane drawing path costs ~14 ms a frame on llvmpipe (half the
    frame at 640x480), a box of the same extent nothing measurable, and
    looks the same from above.  This is the renderer's own copy of the
    model: contacts and the plant are unaffected (an infinite plane, size 0,
    becomes a 100 m box).
    """
    h = PLANE_AS_BOX_HALF_THICKNESS
    for g in np.nonzero(model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE)[0]:
        sx, sy = (float(v) if v > 0 else infinite for v in model.geom_size[g, :2])
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, model.geom_quat[g])
        normal = R.reshape(3, 3)[:, 2]
        model.geom_type[g] = mujoco.mjtGeom.mjGEOM_BOX
        model.geom_size[g] = (sx, sy, h)
        model.geom_pos[g] = model.geom_pos[g] - h * normal
        model.geom_rbound[g] = math.sqrt(sx * sx + sy * sy + h * h)
        model.geom_aabb[g] = (0.0, 0.0, 0.0, sx, sy, h)


@dataclass(frozen=True)
class PoseMap:
    """Joint addresses and the affine NED -> world map of a vehicle model."""

    qpos_x: int
    qpos_y: int
    qpos_z: int
    qpos_psi: int
    qpos_theta: int
    body: int
    origin: np.ndarray  # world position of the body at NED (0, 0, 0)
    A: np.ndarray  # world = origin + A @ ned
    free: int = -1  # qpos address of a free joint (REMUS 100), posed from (x, y, z, phi, theta, psi)

    def world(self, ned: np.ndarray) -> np.ndarray:
        """(N, 3) NED positions -> (N, 3) world positions."""
        return self.origin + np.asarray(ned, dtype=float) @ self.A.T

    def set_qpos(self, model, qpos, eta, phi: float = 0.0) -> None:
        """Pose the vehicle at eta = (x, y, z, theta, psi) and roll phi; other joints at qpos0."""
        x, y, z, theta, psi = (float(v) for v in eta)
        qpos[:] = model.qpos0
        if self.free >= 0:
            import mujoco

            qpos[self.free : self.free + 3] = (x, -y, -z)
            # R_mj = F R_zyx(phi, theta, psi) F: the quaternion of F's conjugation of R
            F = np.diag([1.0, -1.0, -1.0])
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, (F @ _rotation_zyx(phi, theta, psi) @ F).flatten())
            qpos[self.free + 3 : self.free + 7] = quat
            return
        qpos[self.qpos_x] = x
        qpos[self.qpos_y] = y
        qpos[self.qpos_z] = z
        qpos[self.qpos_psi] = psi
        qpos[self.qpos_theta] = theta


def _qpos_adr(model, mujoco, name):
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0:
        raise ScenarioError(
            "render.model",
            name,
            "the vehicle model needs joints x, y, z (slide), "
            "yaw, pitch (hinge) with qpos = the paper's (x, y, z, psi, theta)",
        )
    return int(model.jnt_qposadr[jid])


def ned_to_world_map(model, body: str = "auv") -> PoseMap:
    """Read the NED -> world map from the model's kinematics.

    The slides are linear, so setting each to 1 m in turn gives the columns of
    the map exactly (a finite difference of an affine function).
    """
    import mujoco

    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    free = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "remus100")
    if (
        bid < 0
        and free >= 0
        and model.body_jntnum[free] == 1
        and model.jnt_type[model.body_jntadr[free]] == mujoco.mjtJoint.mjJNT_FREE
    ):
        # models/remus100: a free body in the world x north, y west, z up (world = diag(1, -1, -1) NED)
        adr = int(model.jnt_qposadr[model.body_jntadr[free]])
        return PoseMap(
            adr, adr + 1, adr + 2, -1, -1, body=free, origin=np.zeros(3), A=np.diag([1.0, -1.0, -1.0]), free=adr
        )
    if bid < 0:
        raise ScenarioError(
            "render.model", body, "the vehicle model needs a body named 'auv' (joints) or 'remus100' (a free joint)"
        )
    adr = [_qpos_adr(model, mujoco, n) for n in ("x", "y", "z", "yaw", "pitch")]
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    origin = data.xpos[bid].copy()
    cols = []
    for a in adr[:3]:
        data.qpos[:] = model.qpos0
        data.qpos[a] += 1.0
        mujoco.mj_kinematics(model, data)
        cols.append(data.xpos[bid] - origin)
    return PoseMap(*adr, body=bid, origin=origin, A=np.column_stack(cols))


def _rotation_zyx(phi, theta, psi) -> np.ndarray:
    """Fossen's R(Theta), body to NED (zyx Euler angles)."""
    cf, sf, ct, st, cp, sp = (
        math.cos(phi),
        math.sin(phi),
        math.cos(theta),
        math.sin(theta),
        math.cos(psi),
        math.sin(psi),
    )
    return np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
            [-st, ct * sf, ct * cf],
        ]
    )


# ---------------------------------------------------------------- sampling
def frame_times(results, fps: float) -> np.ndarray:
    """Frame instants t = t0 + i/fps covering the run (at least one frame)."""
    t = results.time
    span = float(t[-1] - t[0]) if len(t) else 0.0
    n = max(1, int(math.floor(span * fps + 1e-9)))
    return float(t[0]) + np.arange(n) / fps


def sample_indices(results, times: np.ndarray) -> np.ndarray:
    """Index of the logged sample nearest each time (the log is uniform in time)."""
    t = results.time
    idx = np.searchsorted(t, times)
    idx = np.clip(idx, 0, len(t) - 1)
    prev = np.clip(idx - 1, 0, len(t) - 1)
    closer_prev = np.abs(t[prev] - times) <= np.abs(t[idx] - times)
    return np.where(closer_prev, prev, idx)


# ---------------------------------------------------------------- renderer
_RGBA_PATH = np.array([0.2, 0.95, 0.45, 1.0], np.float32)
_RGBA_TRAIL = np.array([1.0, 0.55, 0.15, 1.0], np.float32)
_RGBA_TARGET = np.array([1.0, 0.2, 0.25, 1.0], np.float32)
_RGBA_LOS = np.array([1.0, 0.35, 0.35, 0.8], np.float32)


class RunRenderer:
    """Renders the frames of one run; ``frame(i)`` is an (H, W, 3) uint8 image.

    Extra geoms live after the model's geoms in the mjvScene:
    ``[path ... | target | LOS line | trail ...]``.  ``mjv_updateScene`` only
    rewrites the model's geoms and resets ``ngeom``, so the static path and
    the trail written so far are kept between frames and only the target,
    the LOS line and the new trail segments are written each frame
    (a Python-level ``mjv_connector`` costs ~20 us; 800 of them per frame
    would be a third of the frame budget).
    """

    def __init__(self, results, options: RenderOptions | None = None, model_path=None):
        self.mujoco = mujoco = _import_mujoco()
        self.results = results
        self.options = o = options or RenderOptions()
        self.panel_height = int(round(o.height * o.panel_fraction)) // 2 * 2 if o.panel else 0
        self.view_height = o.height - self.panel_height
        self.view_width = o.width // 2 if o.camera == "both" else o.width
        n_valid = self._valid_samples(results)
        self.n = n_valid
        eta = results["eta"][:n_valid]
        ref = results["reference"][:n_valid]
        depth = float(np.nanmax(np.concatenate([eta[:, 2], ref[:, 2]]))) if n_valid else 10.0
        if model_path is None:
            model_path = default_scene_path(results.scenario.get("vehicle", {}).get("model"))
        self.model = load_scene(
            model_path, o, seabed_depth=max(depth + 4.0, 4.0), width=self.view_width, height=self.view_height
        )
        self.data = mujoco.MjData(self.model)
        self.pose = ned_to_world_map(self.model)
        self._setup_propeller()
        # every geom the trail, path, target and LOS line need, plus the model's own
        max_geom = self.model.ngeom + o.path_points + 8 + int(results.time[-1] / o.trail_step + 2) + 1000
        try:
            self.renderer = mujoco.Renderer(self.model, self.view_height, self.view_width, max_geom=max_geom)
        except Exception as err:  # the GL context failed: name the fix
            raise GLBackendError(
                f"MuJoCo could not start an offscreen OpenGL context with "
                f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r} ({type(err).__name__}: {err}); " + INSTALL_HINT
            ) from err
        flags = self.renderer.scene.flags
        rf = mujoco.mjtRndFlag
        flags[rf.mjRND_SHADOW] = int(o.shadows)
        flags[rf.mjRND_REFLECTION] = int(o.reflections)
        flags[rf.mjRND_FOG] = int(o.fog)
        flags[rf.mjRND_SKYBOX] = 1
        self.world_eta = self.pose.world(eta[:, :3])
        self.world_ref = self.pose.world(ref[:, :3])
        self.world_target = self.pose.world(results["target"][:n_valid])
        self.cameras = self._cameras()
        self._base_ngeom = None
        self._trail_written = 0
        self._trail_idx = self._trail_indices()
        self._view = np.empty((self.view_height, self.view_width, 3), np.uint8)
        self.panel = None
        if o.panel:
            from .render_overlay import Panel

            self.panel = Panel(results, o.width, self.panel_height, n_valid)

    def update_samples(self, lo: int, hi: int):
        """Re-read log rows lo:hi of a run that is still being written (a
        Gymnasium episode rendered as it goes); rows before ``lo`` must not
        have changed since they were drawn."""
        self.world_eta[lo:hi] = self.pose.world(self.results["eta"][lo:hi, :3])
        self.world_target[lo:hi] = self.pose.world(self.results["target"][lo:hi])

    # -------------------------------------------------------------- setup
    @staticmethod
    def _valid_samples(results) -> int:
        """Samples with a finite pose (a failed run's last row can hold NaN)."""
        eta = results["eta"]
        ok = np.all(np.isfinite(eta), axis=1) & np.all(np.isfinite(results["reference"]), axis=1)
        if not ok.any():
            raise ScenarioError("RUN_DIR", "results", "a run with at least one finite sample of eta")
        bad = np.nonzero(~ok)[0]
        return int(bad[0]) if len(bad) else len(eta)

    def _trail_indices(self):
        t = self.results.time[: self.n]
        step = max(1, int(round(self.options.trail_step / max(float(t[1] - t[0]), 1e-9)))) if len(t) > 1 else 1
        return np.arange(0, self.n, step)

    def _cameras(self):
        mujoco = self.mujoco
        wanted = ("chase", "overview") if self.options.camera == "both" else (self.options.camera,)
        cams = []
        for name in wanted:
            computed = self.options.framing == "free" or (self.options.framing == "fit" and name == "overview")
            cid = -1 if computed else mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, name)
            if cid >= 0:
                cams.append((name, cid))
                continue
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            if name == "chase":  # placed behind the vehicle each frame (_follow)
                cam.distance = 3.0
                cam.elevation = -15.0
            else:
                pts = np.vstack([self.world_ref, self.world_eta])
                lo, hi = pts.min(axis=0), pts.max(axis=0)
                cam.lookat[:] = 0.5 * (lo + hi)
                radius = max(0.5 * float(np.linalg.norm(hi - lo)), 2.0)
                fovy = math.radians(float(self.model.vis.global_.fovy))
                cam.distance = 1.1 * radius / math.sin(0.5 * fovy)
                # look across the path's long horizontal axis, from above
                xy = pts[:, :2] - pts[:, :2].mean(axis=0)
                _, _, vt = np.linalg.svd(xy, full_matrices=False)
                axis = vt[0]
                cam.azimuth = math.degrees(math.atan2(axis[1], axis[0])) + 90.0
                cam.elevation = -30.0
            self._free = getattr(self, "_free", {})
            self._free[name] = cam
            cams.append((name, cam))
        return cams

    # -------------------------------------------------------------- geoms
    def _connector(self, i, kind, width, a, b, rgba):
        mujoco = self.mujoco
        g = self.renderer.scene.geoms[i]
        mujoco.mjv_initGeom(g, kind, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
        mujoco.mjv_connector(g, kind, width, a, b)
        g.category = mujoco.mjtCatBit.mjCAT_DECOR

    def _write_static(self):
        mujoco = self.mujoco
        scene = self.renderer.scene
        base = scene.ngeom
        self._base_ngeom = base
        idx = np.linspace(0, self.n - 1, min(self.options.path_points + 1, self.n)).round().astype(int)
        pts = self.world_ref[idx]
        for j in range(len(pts) - 1):
            self._connector(base + j, mujoco.mjtGeom.mjGEOM_LINE, 3.0, pts[j], pts[j + 1], _RGBA_PATH)
        self._n_path = max(len(pts) - 1, 0)
        self._trail_written = 0

    def _static_intact(self) -> bool:
        """The reuse of geoms past ``ngeom`` relies on mjv_updateScene leaving
        them alone (true of MuJoCo 3-4); check the first path geom anyway."""
        if self._n_path == 0:
            return True
        g = self.renderer.scene.geoms[self._base_ngeom]
        return g.type == self.mujoco.mjtGeom.mjGEOM_LINE and abs(float(g.rgba[1]) - float(_RGBA_PATH[1])) < 1e-6

    def _write_dynamic(self, k):
        mujoco = self.mujoco
        scene = self.renderer.scene
        base = self._base_ngeom + self._n_path
        target = self.world_target[k]
        g = scene.geoms[base]
        mujoco.mjv_initGeom(
            g, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([0.07, 0.07, 0.07]), target, np.eye(3).ravel(), _RGBA_TARGET
        )
        g.category = mujoco.mjtCatBit.mjCAT_DECOR
        self._connector(base + 1, mujoco.mjtGeom.mjGEOM_LINE, 1.5, self.world_eta[k], target, _RGBA_LOS)
        n_extra = 2
        if self.options.trail:
            ti = self._trail_idx
            upto = int(np.searchsorted(ti, k, side="right"))  # trail points at or before sample k
            if upto < self._trail_written + 1:  # went back in time (a still): rewrite
                self._trail_written = 0
            start = base + 2
            for j in range(max(self._trail_written, 0), max(upto - 1, 0)):
                self._connector(
                    start + j,
                    mujoco.mjtGeom.mjGEOM_LINE,
                    2.5,
                    self.world_eta[ti[j]],
                    self.world_eta[ti[j + 1]],
                    _RGBA_TRAIL,
                )
            self._trail_written = max(upto - 1, 0)
            n_extra += self._trail_written
            # the last segment, from the last trail point to the vehicle
            if upto >= 1:
                self._connector(
                    start + self._trail_written,
                    mujoco.mjtGeom.mjGEOM_LINE,
                    2.5,
                    self.world_eta[ti[upto - 1]],
                    self.world_eta[k],
                    _RGBA_TRAIL,
                )
                n_extra += 1
        scene.ngeom = self._base_ngeom + self._n_path + n_extra

    # -------------------------------------------------------------- frames
    def set_pose(self, k: int):
        mujoco, d = self.mujoco, self.data
        phi = float(self.results["roll"][k][0]) if "roll" in self.results.layout.names else 0.0
        self.pose.set_qpos(self.model, d.qpos, self.results["eta"][k], phi)
        self._spin_propeller(k)
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_camlight(self.model, d)

    PROPELLER_TURNS_PER_METRE = 3.0  # a visible spin (1-2 turns/s at 0.5 m/s), not a propeller model

    def _setup_propeller(self):
        """The blade geoms (names starting 'blade') turn about the body x axis
        through the hub with the distance travelled, so the propeller reads as
        one in a video.  Only this renderer's copy of the model is touched."""
        mujoco, m = self.mujoco, self.model
        body = self.pose.body
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(m.ngeom)]
        self._blades = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body and names[g].startswith("blade")]
        if not self._blades:
            return
        hub = [g for g in range(m.ngeom) if names[g] == "propeller_hub"]
        pivot = m.geom_pos[hub[0]].copy() if hub else np.array([m.geom_pos[self._blades].mean(axis=0)[0], 0, 0])
        self._blade_pivot = pivot
        self._blade_pos0 = m.geom_pos[self._blades].copy()
        self._blade_quat0 = m.geom_quat[self._blades].copy()
        u = self.results["nu"][: self.n, 0]
        t = self.results.time[: self.n]
        dist = np.concatenate([[0.0], np.cumsum(0.5 * (u[1:] + u[:-1]) * np.diff(t))]) if self.n > 1 else np.zeros(1)
        self._blade_angle = 2.0 * math.pi * self.PROPELLER_TURNS_PER_METRE * dist

    def _spin_propeller(self, k: int):
        if not self._blades:
            return
        mujoco, m = self.mujoco, self.model
        a = float(self._blade_angle[min(k, self.n - 1)])
        c, s_ = math.cos(a), math.sin(a)
        rot = np.array([[1.0, 0.0, 0.0], [0.0, c, -s_], [0.0, s_, c]])
        q = np.array([math.cos(a / 2), math.sin(a / 2), 0.0, 0.0])
        out = np.empty(4)
        for i, g in enumerate(self._blades):
            m.geom_pos[g] = self._blade_pivot + rot @ (self._blade_pos0[i] - self._blade_pivot)
            mujoco.mju_mulQuat(out, q, self._blade_quat0[i])
            m.geom_quat[g] = out

    def _follow(self, k: int):
        """Put a computed chase camera behind the vehicle, along its heading."""
        cam = getattr(self, "_free", {}).get("chase")
        if cam is None:
            return
        psi = float(self.results["eta"][k][4])
        heading = self.pose.A @ np.array([math.cos(psi), math.sin(psi), 0.0])
        cam.lookat[:] = self.world_eta[k]
        cam.azimuth = math.degrees(math.atan2(heading[1], heading[0]))

    def render_view(self, k: int, camera) -> np.ndarray:
        r = self.renderer
        r.update_scene(self.data, camera=camera)
        if self._base_ngeom is None or r.scene.ngeom != self._base_ngeom or not self._static_intact():
            self._write_static()
        self._write_dynamic(k)
        return r.render(out=self._view)

    def frame_at(self, k: int, t: float | None = None, out: np.ndarray | None = None) -> np.ndarray:
        """The composed frame (views + panel) at log sample k."""
        o = self.options
        frame = out if out is not None else np.empty((o.height, o.width, 3), np.uint8)
        self.set_pose(k)
        self._follow(k)
        x = 0
        for name, cam in self.cameras:
            view = self.render_view(k, cam)
            frame[: self.view_height, x : x + self.view_width] = view
            x += self.view_width
        if x < o.width:  # an odd split leaves one column
            frame[: self.view_height, x:] = 0
        if self.panel is not None:
            self.panel.draw(frame, k, self.view_height, labels=[n for n, _ in self.cameras], view_width=self.view_width)
        return frame

    def close(self):
        self.renderer.close()


# ---------------------------------------------------------------- outputs
def _writer(path, width, height, fps, options: RenderOptions):
    import imageio_ffmpeg

    w = imageio_ffmpeg.write_frames(
        str(path),
        (width, height),
        fps=fps,
        codec="libx264",
        quality=None,
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",
        macro_block_size=2,
        ffmpeg_log_level="error",
        output_params=["-preset", options.preset, "-crf", str(options.crf), "-movflags", "+faststart"],
    )
    w.send(None)
    return w


def check_video(path, frames: int) -> None:
    """Raise OSError unless the video at ``path`` is complete, with ``frames`` frames.

    imageio-ffmpeg's writer does not look at ffmpeg's exit status: when ffmpeg fails while writing the
    trailer (the disk filled: "No space left on device"), ``close()`` returns as if all were well and the
    MP4 has no moov atom.  So the written file is read back: ffmpeg demuxes it (``-c copy``, no decoding:
    a few milliseconds per second of video) and counts its packets.
    """
    import subprocess

    import imageio_ffmpeg

    cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-v", "error", "-stats", "-i", str(path)]
    cmd += ["-map", "0:v:0", "-c", "copy", "-f", "null", "-"]
    try:
        done = subprocess.run(cmd, capture_output=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as err:
        raise OSError(errno.EIO, f"the video could not be read back to check it ({err})", str(path)) from None
    text = done.stderr.decode(errors="replace")
    found = re.findall(r"frame=\s*(\d+)", text)
    got = int(found[-1]) if found else 0
    if done.returncode != 0 or got != frames:
        why = text.strip().splitlines()[0] if text.strip() else f"ffmpeg exit status {done.returncode}"
        raise OSError(
            errno.EIO,
            f"the video writer failed: the file holds {got} of {frames} frames, unreadable ({why}); the disk may "
            "be full",
            str(path),
        )


def render_video(results, out, options: RenderOptions | None = None, model_path=None, progress=None) -> dict:
    """Write the run as an H.264 MP4; returns {frames, seconds, path, ...}."""
    import time as _time

    options = options or RenderOptions()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    note(out, "render")  # a run's video in the run's folder: named in its manifest, before it is written
    start = _time.perf_counter()
    rr = RunRenderer(results, options, model_path)
    times = frame_times(results, options.fps)
    idx = sample_indices(results, times)
    idx = np.minimum(idx, rr.n - 1)
    frame = np.empty((options.height, options.width, 3), np.uint8)
    t_render = 0.0
    n_frames = 0
    # the video goes to a temporary file beside ``out`` and replaces it only when complete:
    # an interrupted render leaves the earlier video, not a partial one
    with replacing(out) as tmp:
        writer = _writer(tmp, options.width, options.height, options.fps, options)
        try:
            for i, k in enumerate(idx):
                a = _time.perf_counter()
                rr.frame_at(int(k), out=frame)
                t_render += _time.perf_counter() - a
                writer.send(frame)
                n_frames += 1
                if progress is not None:
                    progress(i + 1, len(idx))
            if results.failure is not None and options.hold_failure > 0:
                for _ in range(int(round(options.hold_failure * options.fps))):
                    writer.send(frame)
                    n_frames += 1
        finally:
            writer.close()  # imageio-ffmpeg's close ignores ffmpeg's exit status: check_video reads it back
            rr.close()
        check_video(tmp, n_frames)  # before it replaces the earlier video: a failed one is discarded
    total = _time.perf_counter() - start
    return {
        "path": str(out),
        "frames": n_frames,
        "width": options.width,
        "height": options.height,
        "fps": options.fps,
        "seconds": total,
        "render_seconds": t_render,
        "gl": os.environ.get("MUJOCO_GL", ""),
    }


def render_still(
    results, out, time: float | None = None, options: RenderOptions | None = None, model_path=None
) -> Path:
    """One frame as a PNG at ``time`` (default: the last valid sample)."""
    import imageio.v3 as iio

    options = options or RenderOptions()
    rr = RunRenderer(results, options, model_path)
    try:
        if time is None:
            k = rr.n - 1
        else:
            k = int(min(sample_indices(results, np.array([float(time)]))[0], rr.n - 1))
        img = rr.frame_at(k)
    finally:
        rr.close()
    out = Path(out)
    note(out, "render")
    with replacing(out) as tmp:
        iio.imwrite(tmp, img, extension=out.suffix or ".png")
    return out


# ---------------------------------------------------------------- synthetic run
def demo_results(duration: float = 40.0, dt: float = 0.001, scenario=None, fail_at: float | None = None):
    """A synthetic run for tests, benchmarks and docs (no controller involved).

    The vehicle starts at the scenario's initial position and converges onto
    the reference p_h(t) with a 2 s time constant, heading along the path
    tangent (theta, psi from the velocity direction, Eq. (4) with v = w = 0).
    The errors, bounds and triggers are plausible shapes, not a closed loop:
    the renderer and the figures only read the log.  ``fail_at`` ends the log
    there with a recorded failure (a failed run must still render).
    """
    from ..engine.results import Results, column_layout
    from ..schema.scenario import load_scenario

    sc = scenario if scenario is not None else load_scenario(None)
    sc_dict = sc.to_dict()
    sc_dict["simulation"]["duration"] = float(duration)  # the log's own length
    end = duration if fail_at is None else min(duration, fail_at)
    n = int(round(end / dt)) + 1
    t = np.arange(n) * dt
    ref = sc.reference.series(t)
    p_h = ref[:, 0]
    v_h = ref[:, 1]
    start = np.asarray(sc.initial.eta[:3], float)
    decay = np.exp(-t / 2.0)[:, None]
    pos = p_h + (start - p_h[0]) * decay
    vel = np.gradient(pos, dt, axis=0) if n > 1 else v_h
    psi = np.unwrap(np.arctan2(vel[:, 1], vel[:, 0]))
    theta = np.arctan2(-vel[:, 2], np.hypot(vel[:, 0], vel[:, 1]))
    eta = np.column_stack([pos, theta, psi])
    speed = np.linalg.norm(vel, axis=1)
    nu = np.column_stack([speed, np.zeros((n, 4))])
    layout = column_layout(("los", "delta", "bound"))
    log = np.zeros((n, layout.width))
    rng = np.random.default_rng(0)

    def put(name, value):
        log[:, layout.slice(name)] = value

    put("time", t)
    put("eta", eta)
    put("nu", nu)
    put("reference", p_h)
    put("target", p_h)
    e = np.linalg.norm(pos - p_h, axis=1)
    delta = np.column_stack([e, 0.4 * decay[:, 0] * np.cos(0.7 * t), -0.5 * decay[:, 0] * np.sin(0.5 * t)])
    delta += 0.01 * np.sin(np.outer(t, [3.1, 2.3, 1.7]))
    put("los", delta)
    put("delta", delta)
    bound = 1.5 / (np.exp(0.9 * t + 0.05) - 1.0 + 1e-9)[:, None] * np.ones((1, 3)) + 0.55 * 0.68
    bound = np.minimum(bound, 30.0)
    put("bound", bound)
    limits = np.asarray(sc.actuators.limits, float)
    command = limits * np.column_stack(
        [np.cos(0.3 * t) * (0.3 + 1.5 * decay[:, 0]), np.sin(0.5 * t) * (0.2 + decay[:, 0]), np.cos(0.4 * t) * 0.3]
    )
    rate = 5.0 + 45.0 * decay[:, 0]  # events per second
    fired = rng.random((n, 3)) < (rate * dt)[:, None]
    fired[0] = True
    held = np.empty_like(command)
    last = command[0].copy()
    for k in range(n):  # zero-order hold between events, as (48)-(51)
        last = np.where(fired[k], command[k], last)
        held[k] = last
    applied = np.clip(held, -limits, limits)
    put("command", command)
    put("held", held)
    put("applied", applied)
    put("triggered", fired.astype(float))
    put("saturated", (applied != held).astype(float))
    put("uncertainty", np.full((n, 11), 0.1))
    failure = None
    if fail_at is not None and fail_at < duration:
        failure = {"time": float(t[-1]), "channel": "q", "reason": "synthetic failure (demo_results)"}
    return Results(log=log, layout=layout, scenario=sc_dict, failure=failure, plant="synthetic")


__all__ = [
    "RenderOptions",
    "RunRenderer",
    "GLBackendError",
    "choose_gl_backend",
    "probe_gl_backend",
    "load_scene",
    "ned_to_world_map",
    "frame_times",
    "sample_indices",
    "render_video",
    "render_still",
    "default_scene_path",
    "demo_results",
]
