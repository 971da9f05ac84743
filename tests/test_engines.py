"""The compiled loop against plain Python, the two engines against each other, and a plugin.

* ``NUMBA_DISABLE_JIT=1`` runs the same block functions as plain Python (a
  child process, since the switch is read at import): over 1 s of the paper
  scenario the logs agree within 1e-12 (relative to 1 + |x|).  Both call the
  C library's transcendental functions in the same order, so in practice
  they agree to the bit; 1e-12 is the issue's tolerance.
* ``engine="python"`` (the loop over the component interfaces) and
  ``engine="compiled"`` (one compiled kernel) agree on the paper scenario:
  trajectory over the first second within 1e-9, summary within 1 % on the
  mean errors and a few triggers.
* A third-party-style controller, written here in plain Python and found
  through an entry point, runs in the Python loop automatically.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from importlib.metadata import EntryPoint

import numpy as np
import pytest

from auv_mujoco.base import registry
from auv_mujoco.base.params import param
from auv_mujoco.controllers.base import Controller, ControlOutput
from auv_mujoco.engine.simulation import resolve_engine, simulate
from auv_mujoco.schema.scenario import load_scenario

CHILD = textwrap.dedent("""
    import sys
    import numpy as np
    from auv_mujoco.core import jit
    from auv_mujoco.schema.scenario import load_scenario
    from auv_mujoco.engine.simulation import simulate
    assert jit.DISABLED
    results = simulate(load_scenario(None, ["simulation.duration=1.0"]), engine="compiled")
    np.save(sys.argv[1], results.log)
""")


def test_compiled_kernel_equals_plain_python_over_one_second(tmp_path):
    out = tmp_path / "plain.npy"
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    proc = subprocess.run([sys.executable, "-c", CHILD, str(out)], env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    plain = np.load(out)
    compiled = simulate(load_scenario(None, ["simulation.duration=1.0"]), engine="compiled")
    assert compiled.extra["engine"] == "compiled"
    assert plain.shape == compiled.log.shape == (1001, compiled.layout.width)
    assert np.max(np.abs(compiled.log - plain) / (1.0 + np.abs(plain))) <= 1e-12


@pytest.fixture(scope="module")
def both_engines():
    sc = load_scenario(None)
    return simulate(sc, engine="compiled"), simulate(sc, engine="python")


def test_engines_agree_on_the_first_second(both_engines):
    compiled, python = both_engines
    assert compiled.extra["engine"] == "compiled" and python.extra["engine"] == "python"
    first = compiled.time <= 1.0 + 1e-12
    assert np.max(np.abs(compiled.log[first] - python.log[first])) <= 1e-9


def test_engines_agree_on_the_paper_scenario_summary(both_engines):
    a, b = (r.summary() for r in both_engines)
    assert a["completed"] and b["completed"] and a["samples"] == b["samples"] == 40001
    for key in ("rho", "theta", "phi"):
        assert b["mean_abs_error"][key] == pytest.approx(a["mean_abs_error"][key], rel=0.01)
    for ch in "uqr":
        assert abs(a["triggers"][ch] - b["triggers"][ch]) <= 3
    assert b["distance_to_reference"]["mean_after_tc"] == pytest.approx(
        a["distance_to_reference"]["mean_after_tc"], rel=0.01
    )


def test_unknown_engine_is_refused():
    from auv_mujoco.base.errors import ScenarioError

    with pytest.raises(ScenarioError, match="engine"):
        simulate(load_scenario(None, ["simulation.duration=0.01"]), engine="gpu")


# --------------------------------------------------------------------------- a plugin controller
@dataclass(frozen=True)
class PursuitParams:
    speed_gain: float = param(40.0, gt=0, doc="N per m of range")
    heading_gain: float = param(30.0, gt=0, doc="N m per rad of bearing error")
    damping: float = param(20.0, ge=0, doc="N m s per rad of turn rate")


class PursuitController(Controller):
    """A third party's controller in plain Python: pure pursuit of p_h.

    Surge force proportional to the range, pitch and yaw moments proportional
    to the elevation and bearing of p_h seen from the vehicle, with rate
    damping.  Logs the LOS errors as its one diagnostic."""

    Params = PursuitParams
    DIAGNOSTICS = ("los",)

    def __init__(self, params, scenario):
        self.p = params

    def reset(self):
        pass

    @staticmethod
    def bearing(eta, target):
        x, y, z, theta, psi = eta
        dx, dy, dz = target[0] - x, target[1] - y, target[2] - z
        rho = math.sqrt(dx * dx + dy * dy + dz * dz)
        azimuth = math.atan2(dy, dx) - psi
        azimuth = math.atan2(math.sin(azimuth), math.cos(azimuth))
        elevation = math.atan2(-dz, math.hypot(dx, dy)) - theta
        return rho, elevation, azimuth

    def compute(self, t, eta, nu, reference, saturated):
        p = self.p
        rho, elevation, azimuth = self.bearing(eta, reference.p)
        command = (
            p.speed_gain * rho * math.cos(azimuth),
            p.heading_gain * elevation - p.damping * nu[3],
            p.heading_gain * azimuth - p.damping * nu[4],
        )
        los = (rho, elevation, azimuth)
        return ControlOutput(command, (0.0, 0.0, 0.0), (los,), tuple(reference.p))


@pytest.fixture
def pursuit_plugin(monkeypatch):
    """PursuitController registered as a third party would: an entry point in group auv_mujoco.controllers."""
    point = EntryPoint(name="pursuit", value=f"{__name__}:PursuitController", group=registry.GROUPS["controllers"])
    real = registry.entry_points

    def entry_points(group=None, **kw):
        found = list(real(group=group, **kw))
        return found + [point] if group == registry.GROUPS["controllers"] else found

    monkeypatch.setattr(registry, "entry_points", entry_points)
    registry._installed.cache_clear()  # the registry keeps what it read per sys.path: read the patched table
    yield ['controller.name="pursuit"', 'trigger.name="periodic"']
    registry._installed.cache_clear()


def test_plugin_controller_runs_in_the_python_loop(pursuit_plugin):
    sc = load_scenario(None, pursuit_plugin + ["simulation.duration=20"])
    assert resolve_engine(sc, "compiled") == "python"  # chosen automatically: no compiled kernel
    res = simulate(sc, engine="compiled")
    assert res.extra["engine"] == "python" and res.completed
    # the logged command is the plugin's law, recomputed here from the logged state
    p = sc.controller.params
    limits = np.array(sc.actuators.limits)
    for k in (0, 1000, 15000):
        eta, nu = tuple(res["eta"][k]), tuple(res["nu"][k])
        rho, elevation, azimuth = PursuitController.bearing(eta, tuple(res["reference"][k]))
        expect = (
            p.speed_gain * rho * math.cos(azimuth),
            p.heading_gain * elevation - p.damping * nu[3],
            p.heading_gain * azimuth - p.damping * nu[4],
        )
        np.testing.assert_allclose(res["command"][k], expect, rtol=1e-12, atol=1e-12)
        # periodic trigger, every sample: held = command; saturation (6) on it
        np.testing.assert_array_equal(res["held"][k], res["command"][k])
        np.testing.assert_array_equal(res["applied"][k], np.clip(res["command"][k], -limits, limits))
    # and the vehicle does what pursuit does: it closes on p_h (from 1.7 m off, 10 m away after 20 s it is not)
    distance = np.linalg.norm(res["eta"][:, :3] - res["reference"], axis=1)
    assert distance[-2000:].mean() < 0.5 * distance[0]


def test_plugin_controller_in_a_batch_and_the_cli(pursuit_plugin, tmp_path):
    from auv_mujoco.cli import main as cli
    from auv_mujoco.engine.batch import RunSet, simulate_batch

    sc = load_scenario(None, pursuit_plugin + ["simulation.duration=0.5"])
    batch = simulate_batch(sc, RunSet.nominal(sc, 2), log_every=1)
    assert batch.engine == "python"
    single = simulate(sc)
    np.testing.assert_array_equal(batch.member(1).log, single.log)
    rc = cli.main(
        [
            "run",
            "--set",
            pursuit_plugin[0],
            "--set",
            pursuit_plugin[1],
            "--set",
            "simulation.duration=0.2",
            "--engine",
            "compiled",
            "--out",
            str(tmp_path / "run"),
            "--json",
        ]
    )
    assert rc == 0
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["samples"] == 201


def test_mujoco_plant_engines_agree():
    # the compiled loop calls mj_step with the compiled hydrodynamics callback; the Python loop steps
    # the same MjData setup through MujocoPlant.advance (the same compiled callback): the same numbers
    sc = load_scenario(None, ["plant.name=mujoco", "simulation.duration=0.5"])
    compiled, python = simulate(sc, engine="compiled"), simulate(sc, engine="python")
    assert compiled.extra["engine"] == "compiled" and python.extra["engine"] == "python"
    assert compiled.plant == python.plant == "MujocoPlant"
    assert np.max(np.abs(compiled.log - python.log)) <= 1e-9


def test_numba_cache_folder_follows_the_compiled_sources(tmp_path, monkeypatch):
    # numba checks only each cached function's own file; the folder name carries a hash of every
    # module with compiled blocks, so editing a callee (or a constant it reads) starts a new cache
    from auv_mujoco.core import jit

    src = tmp_path / "src"
    src.mkdir()
    block = src / "block.py"
    other = src / "other.py"
    block.write_text("@compiled\ndef f(x):\n    return x\n")
    other.write_text("X = 1\n")
    first = jit.sources_hash([src])
    other.write_text("X = 2\n")  # no compiled code in it: same cache
    assert jit.sources_hash([src]) == first
    block.write_text("@compiled\ndef f(x):\n    return 2 * x\n")
    assert jit.sources_hash([src]) != first
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    folder = jit.cache_directory()
    assert folder.parent == tmp_path / "cache" and folder.name == f"auv_mujoco-{jit.sources_hash()}"
