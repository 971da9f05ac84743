"""REMUS 100 in the closed loop: allocation (inverse of the thrust and fin maps), the physical
saturation, the robustness command, the renderer's free-body pose."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mujoco.components.actuators import RemusAllocation, TorqueLag
from auv_mujoco.schema.scenario import load_scenario


@pytest.fixture(scope="module")
def remus():
    return load_scenario("remus100-tracking")


def forward_maps(sc, cmd, nu):
    """Surge force, pitch and yaw moment of (delta_r, delta_s, n) at body velocity nu, from the README's
    formulas (written here, not the product's)."""
    d_r, d_s, n = cmd
    u, v, w = nu
    rho, a, A, D = 1026.0, 0.8, 2 * 0.00665, 0.14
    Uh2, Uv2, U = u * u + v * v, u * u + w * w, math.sqrt(u * u + v * v + w * w)
    Yr = -0.5 * rho * Uh2 * A * 0.5 * d_r
    Zs = -0.5 * rho * Uv2 * A * 0.7 * d_s
    ns = n / 60
    Ja = 0.944 * U / (ns * D) if ns > 0 else 0.0
    KT = 0.4566 + (0.1798 - 0.4566) / 0.6632 * Ja
    T = rho * D**4 * KT * abs(ns) * ns
    return 0.9 * T + Yr * d_r + Zs * d_s, a * Zs, -a * Yr


@pytest.mark.parametrize(
    "tau, nu",
    [
        ((20.0, 0.5, -0.3), (1.5, 0.05, -0.02)),
        ((-5.0, -1.0, 0.8), (2.0, 0.0, 0.1)),
        ((60.0, 0.0, 0.0), (0.8, 0.0, 0.0)),
    ],
)
def test_allocation_inverts_the_maps(remus, tau, nu):
    alloc = RemusAllocation(remus)
    cmd, delivered, sat = alloc(tau, nu)
    assert sat == (False, False, False)
    np.testing.assert_allclose(forward_maps(remus, cmd, nu), tau, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(delivered, tau, rtol=1e-9, atol=1e-9)


def test_fins_saturate_at_low_speed(remus):
    """The same yaw moment needs 1/U^2 the fin angle: at 0.3 m/s it passes 15 deg, at 1.5 m/s it does not."""
    alloc = RemusAllocation(remus)
    fast = alloc((10.0, 0.0, 1.0), (1.5, 0.0, 0.0))
    slow = alloc((10.0, 0.0, 1.0), (0.3, 0.0, 0.0))
    assert not fast[2][2] and slow[2][2]
    assert slow[0][0] == pytest.approx(remus.actuators.fin_limit)
    assert slow[1][2] < 1.0  # what the saturated rudder delivers
    ratio = alloc((10.0, 0.0, 0.01), (0.75, 0.0, 0.0))[0][0] / alloc((10.0, 0.0, 0.01), (1.5, 0.0, 0.0))[0][0]
    assert ratio == pytest.approx(4.0, rel=1e-9)


def test_torque_lag_is_the_exact_first_order_step(paper):
    sc = paper.with_overrides([("actuators.torque_time_constant", 0.05)])
    lag = TorqueLag(sc)
    out = [lag((1.0, 2.0, -3.0)) for _ in range(100)]
    t = 100 * sc.simulation.dt
    np.testing.assert_allclose(out[-1], np.array([1.0, 2.0, -3.0]) * (1 - math.exp(-t / 0.05)), rtol=1e-12)


def test_tracking_run_logs_roll_and_actuators(remus):
    from auv_mujoco.engine.simulation import simulate

    r = simulate(remus.with_overrides([("simulation.duration", 5.0)]))
    assert r.completed, r.failure
    assert {"roll", "actuator_command", "actuator_actual"} <= set(r.layout.names)
    lim = remus.actuators
    assert np.all(np.abs(r["actuator_actual"][:, :2]) <= lim.fin_limit + 1e-12)
    assert np.all(np.abs(r["actuator_actual"][:, 2]) <= lim.rpm_limit + 1e-9)
    # the commanded rpm pushes the actual rpm through T_n = 1 s: never a jump of more than the lag allows
    dn = np.abs(np.diff(r["actuator_actual"][:, 2]))
    assert dn.max() <= 2 * lim.rpm_limit * remus.simulation.dt / lim.rpm_time_constant + 1e-6


def test_robustness_command(run_cli, tmp_path):
    r = run_cli(
        "robustness",
        "--starts",
        "1",
        "--vehicles",
        "remus100",
        "--duration",
        "remus100=2",
        "--out",
        str(tmp_path / "rob"),
        "--no-progress",
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    rows = (tmp_path / "rob" / "robustness.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 12  # header + 3 currents x 2 noise x 2 actuators
    assert (tmp_path / "rob" / "robustness.png").stat().st_size > 1000
    bad = run_cli("robustness", "--starts", "0", "--out", str(tmp_path / "x"))
    assert bad.returncode == 2 and "--starts" in bad.stderr


def test_render_still_of_remus(run_cli, tmp_path):
    """A run of the tracking scenario renders with REMUS's own scene (in a subprocess: MuJoCo fixes its GL
    backend at its first import)."""
    r = run_cli(
        "run",
        "--scenario",
        "remus100-tracking",
        "--set",
        "simulation.duration=2",
        "--out",
        str(tmp_path / "run"),
        "--no-progress",
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    r = run_cli(
        "render",
        str(tmp_path / "run"),
        "--still",
        str(tmp_path / "s.png"),
        "--width",
        "320",
        "--height",
        "240",
        timeout=300,
    )
    if r.returncode != 0 and "GL" in r.stderr:
        pytest.skip(f"no offscreen GL: {r.stderr.strip()[-200:]}")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "s.png").stat().st_size > 1000


def test_render_pose_of_the_free_body(remus):
    """The renderer puts the free body at F p with orientation F R(phi, theta, psi) F (F = diag(1, -1, -1))."""
    import mujoco
    from scipy.spatial.transform import Rotation

    from auv_mujoco.io.render import RunRenderer, default_scene_path, ned_to_world_map

    model = mujoco.MjModel.from_xml_path(str(default_scene_path("remus100")))
    pose = ned_to_world_map(model)
    assert pose.free >= 0

    from auv_mujoco.engine.results import Layout, Results

    # one logged sample: eta = (x, y, z, theta, psi), roll = (phi, p)
    layout = Layout((("eta", 0, 5), ("roll", 5, 2)))
    results = Results(log=np.array([[3.0, -2.0, 7.0, 0.2, 1.1, 0.4, 0.0]]), layout=layout, scenario={})
    rr = RunRenderer.__new__(RunRenderer)  # only the pose machinery, no GL context
    rr.mujoco, rr.model, rr.pose, rr.data = mujoco, model, pose, mujoco.MjData(model)
    rr._blades = []
    rr.results = results
    rr.set_pose(0)
    body = pose.body
    np.testing.assert_allclose(rr.data.xpos[body], [3.0, 2.0, -7.0], atol=1e-12)
    R = Rotation.from_euler("ZYX", [1.1, 0.2, 0.4]).as_matrix()
    F = np.diag([1.0, -1.0, -1.0])
    np.testing.assert_allclose(rr.data.xmat[body].reshape(3, 3), F @ R @ F, atol=1e-9)


def test_water_speed_allocation_sees_the_current(remus):
    """With a 0.5 m/s current from astern (flowing north, vehicle heading north at 1.5 m/s) the fins feel 1 m/s:
    the water-speed allocation asks (1.5 / 1.0)^2 the rudder angle that the measured-speed one does."""
    from auv_mujoco.components.current import CurrentProcess

    sc = remus.with_overrides([("current.speed", 0.5), ("current.direction", 0.0)])
    current = CurrentProcess(sc.current, sc.simulation.dt, 0)
    full = (0.0, 0.0, 5.0, 0.0, 0.0, 0.0) + (1.5, 0.0, 0.0, 0.0, 0.0, 0.0) + (0.0, 0.0, 900.0)
    ground = RemusAllocation(sc, current)(((10.0, 0.0, 0.2)), (1.5, 0.0, 0.0), full)
    water = RemusAllocation(sc.with_overrides([("actuators.allocation_speed", "water")]), current)(
        (10.0, 0.0, 0.2), (1.5, 0.0, 0.0), full
    )
    assert water[0][0] / ground[0][0] == pytest.approx(2.25, rel=1e-9)


@pytest.mark.parametrize(
    "overrides", [[], [("current.speed", 0.6), ("current.direction", 1.57), ("current.variation", "gauss-markov")]]
)
def test_compiled_remus_loop_equals_the_python_loop(remus, overrides):
    """kernel.remus_chunk (compiled: controller, trigger, allocation, plant) against the Python loop over the same
    blocks: the same log bit for bit (also with a Gauss-Markov current drawn per sample)."""
    from auv_mujoco.engine.simulation import simulate

    sc = remus.with_overrides([("simulation.duration", 10.0)] + overrides)
    a, b = simulate(sc, engine="compiled"), simulate(sc, engine="python")
    assert (a.extra["engine"], b.extra["engine"]) == ("compiled", "python")
    assert a.layout == b.layout and a.completed and b.completed
    np.testing.assert_array_equal(a.log, b.log)


def test_compiled_remus_failure_is_reported_like_the_python_loop(remus):
    """A start at 200 m/s (nonsense on purpose) makes the controller fail at once: the same failure (time,
    channel, reason) and the same log on both engines."""
    from auv_mujoco.engine.simulation import simulate

    sc = remus.with_overrides([("initial.nu", [200.0, 0, 0, 0, 0]), ("simulation.duration", 5.0)])
    a, b = simulate(sc, engine="compiled"), simulate(sc, engine="python")
    assert a.failure is not None and a.failure == b.failure
    assert a.samples == b.samples
    np.testing.assert_array_equal(a.log, b.log)


def test_compiled_remus_plant_failure_is_reported_like_the_python_loop(remus):
    """Pitching up at 10 rad/s from theta = 1.565 rad: the plant reaches |theta| = pi/2 over the first period
    (kernel.remus_chunk's status code 100 + plants.ode.PITCH_LIMIT): the same failure at dt, with sample 0 logged,
    and the same log on both engines."""
    from auv_mujoco.engine.simulation import simulate

    sc = remus.with_overrides(
        [
            ("initial.eta", [0.0, 0.0, 5.0, 1.565, 0.0]),
            ("initial.nu", [1.5, 0, 0, 10.0, 0]),
            ("simulation.duration", 1.0),
        ]
    )
    a, b = simulate(sc, engine="compiled"), simulate(sc, engine="python")
    assert (a.extra["engine"], b.extra["engine"]) == ("compiled", "python")
    assert a.failure == b.failure and a.failure["channel"] == "plant"
    assert a.failure["time"] == pytest.approx(sc.simulation.dt, abs=1e-15) and "reached +-pi/2" in a.failure["reason"]
    assert a.samples == b.samples == 1
    np.testing.assert_array_equal(a.log, b.log)
