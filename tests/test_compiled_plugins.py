"""A third party's controller with its own numba kernel runs on the compiled loop (issue 27).

The example package ``examples/pid_plugin`` (a PID on the LOS errors) is
installed here as a user's would be found: a distribution's metadata with its
entry points on ``sys.path``, read by ``importlib.metadata``.  It has two
implementations of one law: ``pid-los`` in plain Python (the Python loop) and
``pid-los-compiled``, whose ``kernel_spec`` names a numba kernel (the compiled
loop, ``auv_mujoco.engine.loops``).  Checked here:

* the engine is chosen through the interface (``kernel_spec``), not by type:
  the compiled plugin runs compiled, a subclass that overrides ``compute``
  without a kernel runs on the Python loop;
* the compiled loop and the Python loop compute the same numbers on the
  compiled plugin (both call its kernel): equal bit for bit on the analytic
  plant, <= 1e-9 on MuJoCo (as for the built-in, ``test_engines``);
* the independent plain-Python implementation agrees with the kernel to
  1e-9 (it computes the target point and the LOS errors itself);
* batch members equal their single runs bit for bit, on the plugin too;
* the vehicle tracks: on p_h within 0.3 m after 15 s (measured: ~0.1 m);
* a kernel spec the loop cannot import is refused as bad input (exit 2);
* a compiled trigger plugin (send-on-delta) with the paper's controller.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from auv_mujoco.base import registry
from auv_mujoco.engine.simulation import resolve_engine, simulate
from auv_mujoco.schema.scenario import load_scenario

PLUGIN = Path(__file__).resolve().parents[1] / "examples" / "pid_plugin"
PERIODIC = ("trigger.name", "periodic")  # the PID has no v_e, which the paper's trigger (48) needs


@pytest.fixture
def pid_plugin(tmp_path, monkeypatch):
    """examples/pid_plugin installed by entry point: its package and a dist-info folder on sys.path."""
    info = tmp_path / "site" / "auv_pid_los-1.0.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: auv-pid-los\nVersion: 1.0.0\n")
    points = tomllib.loads((PLUGIN / "pyproject.toml").read_text())["project"]["entry-points"]
    lines = [
        f"[{group}]\n" + "".join(f"{name} = {target}\n" for name, target in table.items())
        for group, table in points.items()
    ]
    (info / "entry_points.txt").write_text("\n".join(lines))
    monkeypatch.syspath_prepend(str(PLUGIN))
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    registry._installed.cache_clear()
    yield
    registry._installed.cache_clear()


def scenario(name, *overrides, duration=5.0):
    return load_scenario(
        "paper", [("controller.name", name), PERIODIC, ("simulation.duration", duration)] + list(overrides)
    )


def test_the_plugin_is_found_by_entry_point(pid_plugin):
    assert {"pid-los", "pid-los-compiled"} <= set(registry.names("controllers"))
    assert resolve_engine(scenario("pid-los-compiled")) == "compiled"
    assert resolve_engine(scenario("pid-los")) == "python"


def test_compiled_plugin_engines_agree_bit_for_bit(pid_plugin):
    sc = scenario("pid-los-compiled")
    compiled, python = simulate(sc, engine="compiled"), simulate(sc, engine="python")
    assert compiled.extra["engine"] == "compiled" and python.extra["engine"] == "python"
    assert compiled.completed and compiled.samples == 5001
    np.testing.assert_array_equal(compiled.log, python.log)


def test_plain_python_implementation_agrees_with_the_kernel(pid_plugin):
    kernel = simulate(scenario("pid-los-compiled", duration=10.0))
    plain = simulate(scenario("pid-los", duration=10.0))
    assert plain.extra["engine"] == "python" and kernel.extra["engine"] == "compiled"
    assert plain.layout == kernel.layout
    np.testing.assert_allclose(plain.log, kernel.log, rtol=0, atol=1e-9)


def test_compiled_plugin_on_mujoco(pid_plugin):
    sc = scenario("pid-los-compiled", ("plant.name", "mujoco"), duration=1.0)
    compiled, python = simulate(sc, engine="compiled"), simulate(sc, engine="python")
    assert compiled.extra["engine"] == "compiled" and compiled.plant == "MujocoPlant"
    assert np.max(np.abs(compiled.log - python.log)) <= 1e-9
    ode = simulate(scenario("pid-los-compiled", ("vehicle.model", "roll-constrained"), duration=1.0))
    # the MuJoCo scene is the roll-constrained rigid body, which the analytic plant also has (test_mujoco_crossval):
    # an independent integration of the same physics, under the plugin too
    assert ode.extra["engine"] == "compiled"
    assert np.max(np.abs(compiled["eta"] - ode["eta"])) <= 1e-6


def test_batch_members_equal_single_runs(pid_plugin):
    from auv_mujoco.engine.batch import simulate_batch
    from auv_mujoco.studies.montecarlo import DrawRanges, draw_runs

    sc = scenario("pid-los-compiled", duration=3.0)
    runs = draw_runs(sc, 3, DrawRanges(position=2.0, yaw=1.0), seed=7)
    batch = simulate_batch(sc, runs, log_every=1)
    assert batch.engine == "compiled"
    for i in range(runs.n):
        single = simulate(runs.member_scenario(sc, i))
        np.testing.assert_array_equal(batch.member(i).log, single.log)


def test_the_vehicle_tracks_with_the_plugin(pid_plugin):
    res = simulate(scenario("pid-los-compiled", duration=40.0))
    distance = np.linalg.norm(res["eta"][:, :3] - res["reference"], axis=1)
    after = distance[15000:]
    assert res.completed and after.max() <= 0.3, after.max()
    # forwards, not reversing onto the point: the surge speed stays positive after the start
    assert res["nu"][5000:, 0].min() > 0.0


def test_a_subclass_with_a_new_compute_has_no_kernel(pid_plugin):
    from auv_pid_los import CompiledPidLosController

    class Rewritten(CompiledPidLosController):
        def compute(self, t, eta, nu, reference, saturated):
            return super().compute(t, eta, nu, reference, saturated)

    sc = scenario("pid-los-compiled", duration=0.2)
    ctrl = Rewritten(sc.controller.params, sc)
    assert ctrl.kernel_spec() is None
    assert simulate(sc, controller=ctrl).extra["engine"] == "python"


def test_a_kernel_that_cannot_be_imported_is_bad_input(pid_plugin):
    from auv_pid_los import CompiledPidLosController
    from auv_pid_los.pid import pid_los_step

    from auv_mujoco.base.errors import ScenarioError
    from auv_mujoco.controllers.base import ControllerKernelSpec
    from auv_mujoco.core.jit import compiled

    local = compiled(lambda *args: pid_los_step(*args))

    class Local(CompiledPidLosController):
        def kernel(self):
            spec = super().kernel()
            return ControllerKernelSpec(local, spec.params, spec.state_shape)

    sc = scenario("pid-los-compiled", duration=0.2)
    with pytest.raises(ScenarioError, match="controller.name") as err:
        simulate(sc, controller=Local(sc.controller.params, sc))
    assert "not a top-level function" in str(err.value)


def test_compiled_trigger_plugin(pid_plugin):
    # the paper's controller with a third party's compiled trigger: a loop generated for that pair
    sc = load_scenario("paper", [("trigger.name", "send-on-delta"), ("simulation.duration", 5.0)])
    compiled, python = simulate(sc, engine="compiled"), simulate(sc, engine="python")
    assert compiled.extra["engine"] == "compiled" and compiled.completed
    np.testing.assert_array_equal(compiled.log, python.log)
    # send-on-delta, checked on the log: between transmissions the held command is within the threshold of
    # the command, and a transmission holds the command itself
    threshold = np.array(sc.trigger.params.threshold)
    command, held, fired = compiled["command"], compiled["held"], compiled["triggered"].astype(bool)
    assert fired[0].all()
    assert np.all(np.abs(command - held)[~fired] < np.broadcast_to(threshold, command.shape)[~fired])
    np.testing.assert_array_equal(held[fired], command[fired])
    assert 0 < fired[1:].mean() < 0.5  # it transmits, and far less often than every sample


def test_compiled_plant_plugin(pid_plugin):
    # a third party's 5-DOF plant with its own kernel (quadratic drag): the compiled loop's 5-DOF stage calls it
    sc = load_scenario("paper", [("plant.name", "quadratic-drag"), ("simulation.duration", 5.0)])
    compiled, python = simulate(sc, engine="compiled"), simulate(sc, engine="python")
    assert compiled.extra["engine"] == "compiled" and compiled.completed
    np.testing.assert_array_equal(compiled.log, python.log)
    # the drag slows the vehicle: under the same controller it is slower than on the built-in plant
    builtin = simulate(load_scenario("paper", [("simulation.duration", 5.0)]))
    speed = lambda res: np.linalg.norm(res["nu"][:, :3], axis=1).mean()  # noqa: E731
    assert speed(compiled) < speed(builtin)


def test_plant_plugin_without_drag_is_the_builtin_plant(pid_plugin):
    # with D_q = 0 the plugin integrates Eqs (4)-(5) by its own RK4: the built-in plant's trajectory, computed by
    # other code, to integration round-off (the stage times are summed differently)
    from auv_pid_los import QuadraticDragPlant

    class NoDrag(QuadraticDragPlant):
        DQ = (0.0, 0.0, 0.0, 0.0, 0.0)

    sc = load_scenario("paper", [("simulation.duration", 5.0)])
    plugin, builtin = simulate(sc, plant=NoDrag(sc)), simulate(sc)
    assert plugin.extra["engine"] == "compiled"
    assert np.max(np.abs(plugin["eta"] - builtin["eta"])) <= 1e-9


def test_plant_plugin_reaches_the_closed_form_terminal_speed(pid_plugin):
    # surge alone under a constant thrust: d u + dq u |u| = tau at rest, so u -> (-d + sqrt(d^2 + 4 dq tau)) / (2 dq)
    from auv_pid_los import QuadraticDragPlant

    sc = load_scenario("paper", [("disturbance.model", "none"), ("simulation.duration", 20.0)])
    plant = QuadraticDragPlant(sc)
    plant.reset((0.0, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0))
    for _ in range(20000):  # 20 s: the surge time constant m11 / (d11 + 2 dq u) is about 0.5 s
        state = plant.advance((50.0, 0.0, 0.0), (0.0,) * 11)
    d, dq = sc.vehicle.d[0], QuadraticDragPlant.DQ[0]
    expected = (-d + math.sqrt(d * d + 4.0 * dq * 50.0)) / (2.0 * dq)
    assert abs(state.nu[0] - expected) <= 1e-9 * expected
    assert max(abs(x) for x in state.nu[1:]) <= 1e-12
