"""Every script in examples/ runs, and says what it should."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auv_mujoco.engine.results import Results

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_example(name, *args, cwd=None, timeout=300, prelude=""):
    code = (
        f"import runpy, sys; {prelude}sys.argv = [{str(EXAMPLES / name)!r}] + {list(args)!r}; "
        f"runpy.run_path({str(EXAMPLES / name)!r}, run_name='__main__')"
    )
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONWARNINGS="ignore")
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd, timeout=timeout, env=env, check=False
    )


def test_every_example_is_tested():
    tested = {"gym_baselines.py", "dask_montecarlo.py", "mujoco_callback.py", "results_to_pandas.py"}
    tested |= {"reference_shaping.py", "train_ppo.py"}
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_gym_baselines(tmp_path):
    proc = run_example("gym_baselines.py", "--duration", "2", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = {line.split()[0]: line.split() for line in proc.stdout.splitlines()[1:]}
    assert set(rows) == {"paper", "PD"}
    for name, cells in rows.items():
        total, distance, effort, transmit = (float(x) for x in cells[1:5])
        assert total == pytest.approx(distance + effort + transmit, abs=2e-3)  # printed to 3 decimals
        assert "truncated" in cells
    # the paper policy transmits when its event trigger fires: the CLI run's trigger counts
    from auv_mujoco.engine.simulation import simulate
    from auv_mujoco.schema.scenario import load_scenario

    run = simulate(load_scenario(None, ["simulation.duration=2"]))
    counts = "/".join(str(int(x)) for x in run["triggered"][:-1].sum(axis=0))
    assert rows["paper"][6] == counts


def test_train_ppo(tmp_path):
    pytest.importorskip("stable_baselines3", reason="stable-baselines3 is the optional extra 'rl' (not installed)")
    args = ("--timesteps", "512", "--num-envs", "2", "--duration", "1", "--eval-runs", "2", "--out", "m", "--json")
    proc = run_example("train_ppo.py", *args, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr
    import json

    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["steps"] >= 512 and set(out["table"]) == {"PPO", "random", "zero", "paper"}
    assert (tmp_path / "m" / "ppo.zip").is_file() and (tmp_path / "m" / "vecnormalize.pkl").is_file()
    # the table's verdict is the one its numbers give
    t = out["table"]
    assert out["beats"] == (t["PPO"]["mean"] > t["random"]["mean"] and t["PPO"]["mean"] > t["zero"]["mean"])


def test_dask_montecarlo(tmp_path):
    pytest.importorskip("distributed", reason="dask.distributed is not installed (extra [dask]; ./test installs it)")
    proc = run_example("dask_montecarlo.py", "--runs", "4", "--duration", "0.3", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "4 runs of 0.3 s on dask: 4 completed" in proc.stdout
    assert "identical to the local process pool: True" in proc.stdout


def test_mujoco_callback(tmp_path):
    proc = run_example("mujoco_callback.py", "--duration", "0.5", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    m = re.search(r"(\d+) samples, trigger events", proc.stdout)
    # 500 steps of mj_step: samples at t = 0 ... 0.499 s (the one at 0.5 s is taken at the next step)
    assert m and int(m.group(1)) == 500
    assert list(tmp_path.iterdir()) == []


def test_results_to_pandas_without_the_package(tmp_path, run_cli):
    pytest.importorskip(
        "pandas", reason="pandas is not a dependency of auv-mujoco; the test extra installs it for this example"
    )
    assert run_cli("run", "--set", "simulation.duration=1", "--out", "r", "--json", timeout=300).returncode == 0
    # the script must not need auv_mujoco: importing it is made to fail
    proc = run_example(
        "results_to_pandas.py", str(tmp_path / "r"), cwd=tmp_path, prelude="sys.modules['auv_mujoco'] = None; "
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("1001 samples x ")
    # its table holds what the package's own loader reads
    import runpy

    load_run = runpy.run_path(str(EXAMPLES / "results_to_pandas.py"))["load_run"]
    frame = load_run(tmp_path / "r")
    results = Results.load(tmp_path / "r")
    np.testing.assert_array_equal(frame.index.to_numpy(), results.time)
    np.testing.assert_array_equal(frame[["eta.x", "eta.y", "eta.z", "eta.theta", "eta.psi"]].to_numpy(), results["eta"])
    np.testing.assert_array_equal(frame[["delta.u", "delta.q", "delta.r"]].to_numpy(), results["delta"])
    assert frame.shape == (results.samples, results.layout.width - 1)  # time is the index


def test_reference_shaping_runs_and_compares_paired(tmp_path):
    proc = run_example("reference_shaping.py", "--runs", "2", "--duration", "1", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"^default: median settling .* on p_h from 10 s on: \d of 2$", proc.stdout, re.M)
    assert re.search(r"^paired: faster on \d, slower on \d of 2$", proc.stdout, re.M)
    assert list(tmp_path.iterdir()) == []  # prints only
    bad = run_example("reference_shaping.py", "--runs", "1", "--speed", "0", cwd=tmp_path)
    assert bad.returncode == 2 and "--speed" in bad.stderr


def test_the_joining_reference_starts_across_from_the_vehicle_and_joins_p_h():
    """r(0) differs from the vehicle only along the path's tangent; r = p_h from T on; r' and r''
    are the central differences of r and r' (step 1e-5 s, tolerance 1e-6)."""
    import runpy

    from auv_mujoco.engine.simulation import make_controller
    from auv_mujoco.schema.scenario import load_scenario

    module = runpy.run_path(str(EXAMPLES / "reference_shaping.py"))
    scenario = load_scenario("paper")
    reference = scenario.reference
    eta = (3.0, 7.0, 12.0, 0.1, 0.4)
    wrapper = module["JoiningReference"](make_controller(scenario), 1.5, 2.0)
    r0 = wrapper.shaped(0.0, eta, reference.sample(0.0))
    tangent = np.array(reference.sample(0.0).dp) / np.linalg.norm(reference.sample(0.0).dp)
    gap = np.subtract(eta[:3], r0.p)
    np.testing.assert_allclose(gap - (gap @ tangent) * tangent, 0.0, atol=1e-12)
    T = wrapper.duration
    assert T == pytest.approx(
        max(
            2.0,
            1.875
            * np.linalg.norm(
                np.subtract(eta[:3], reference.sample(0.0).p)
                - (np.subtract(eta[:3], reference.sample(0.0).p) @ tangent) * tangent
            )
            / 1.5,
        )
    )
    for t in (T, T + 1.0):
        r = wrapper.shaped(t, eta, reference.sample(t))
        h = reference.sample(t)
        np.testing.assert_allclose(np.concatenate([r.p, r.dp, r.ddp]), np.concatenate([h.p, h.dp, h.ddp]), atol=1e-12)
    step = 1e-5
    for t in (0.3 * T, 0.5 * T, 0.8 * T):
        before, at, after = (wrapper.shaped(x, eta, reference.sample(x)) for x in (t - step, t, t + step))
        np.testing.assert_allclose(at.dp, (np.subtract(after.p, before.p)) / (2 * step), atol=1e-6)
        np.testing.assert_allclose(at.ddp, (np.subtract(after.dp, before.dp)) / (2 * step), atol=1e-6)


def test_the_joining_reference_on_p_h_is_the_default_run():
    """Started on p_h (no offset to close), the wrapper in the Python loop is the compiled default run, bit for bit."""
    import runpy

    from auv_mujoco.engine.simulation import make_controller, simulate
    from auv_mujoco.schema.scenario import load_scenario

    module = runpy.run_path(str(EXAMPLES / "reference_shaping.py"))
    scenario = load_scenario("paper", [("simulation.duration", 1.0)])
    start = tuple(scenario.reference.sample(0.0).p) + (0.0, 0.0)
    scenario = load_scenario("paper", [("simulation.duration", 1.0), ("initial.eta", list(start))])
    wrapper = module["JoiningReference"](make_controller(scenario), 1.5, 2.0)
    shaped, default = simulate(scenario, controller=wrapper, engine="python"), simulate(scenario)
    assert default.extra["engine"] == "compiled" and shaped.extra["engine"] == "python"
    np.testing.assert_array_equal(shaped.log, default.log)
