"""The MuJoCo plant behind the Plant interface: state maps, determinism,
clean failures, the control-callback loop and the CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from auv_mujoco.components.plants.mujoco_plant import (
    MujocoPlant,
    eta_nu_from_qpos_qvel,
    load_model,
    qpos_qvel_from_eta_nu,
)
from auv_mujoco.engine import mjcb
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import load_scenario

SHORT = ["simulation.duration=2.0", "plant.name=mujoco"]


def test_state_maps_are_inverse_and_match_eq_4():
    rng = np.random.default_rng(3)
    for _ in range(10):
        eta, nu = tuple(rng.uniform(-1.2, 1.2, 5)), tuple(rng.uniform(-2, 2, 5))
        qpos, qvel = qpos_qvel_from_eta_nu(eta, nu)
        x, y, z, th, psi = eta
        u, v, w, q, r = nu
        # Eq. (4), written out independently: z' = -u sin(theta) + w cos(theta), psi' = r / cos(theta)
        assert qvel[2] == pytest.approx(-u * math.sin(th) + w * math.cos(th), abs=1e-13)
        assert qvel[3] == pytest.approx(r / math.cos(th), abs=1e-13)
        assert qpos == (x, y, z, psi, th)
        back_eta, back_nu = eta_nu_from_qpos_qvel(qpos, qvel)
        np.testing.assert_allclose(back_eta + back_nu, eta + nu, atol=1e-12)


def test_reset_reports_the_state_it_was_given():
    sc = load_scenario("paper")
    plant = MujocoPlant(sc)
    s = plant.reset((1.0, 2.0, 3.0, 0.2, -0.4), (0.5, 0.1, -0.1, 0.05, 0.02), t=1.5)
    assert s.t == 1.5
    np.testing.assert_allclose(s.eta + s.nu, (1.0, 2.0, 3.0, 0.2, -0.4, 0.5, 0.1, -0.1, 0.05, 0.02), atol=1e-13)


def test_same_seed_same_trajectory_with_random_uncertainty():
    """Delta redrawn every sample (Section V's second study): two runs, one seed, bit-identical."""
    sc = load_scenario("paper", SHORT + ["uncertainty.mode=random", "uncertainty.delta=1.0", "simulation.seed=7"])
    a, b = simulate(sc), simulate(sc)
    assert a.completed and b.completed
    assert np.array_equal(a.log, b.log)
    other = simulate(sc.with_overrides(["simulation.seed=8"]))
    assert not np.array_equal(a["eta"], other["eta"])  # the seed does reach the plant


@pytest.mark.parametrize(
    "tau, delta, needle",
    [
        ((float("nan"), 0.0, 0.0), (0.0,) * 11, "mjWARN_BADCTRL"),
        ((0.0, 0.0, 0.0), (0.0,) * 10 + (float("inf"),), "mjWARN_BADQACC"),
    ],
)
def test_mujoco_warning_is_a_clean_failure(tau, delta, needle):
    sc = load_scenario("paper")
    plant = MujocoPlant(sc)
    plant.reset(sc.initial.eta, sc.initial.nu)
    with pytest.raises(Exception) as info:
        plant.advance(tau, delta)
    assert type(info.value).__name__ == "SimulationFailure"
    assert info.value.channel == "plant" and needle in info.value.reason


def test_failed_run_records_time_and_reason_on_both_plants():
    """A start at theta = 1.5 rad pitching up at 10 rad/s crosses pi/2 (Assumption 4) after
    (pi/2 - 1.5) / 10 = 7.1 ms whatever the controller does (240 N m on m55 = 22.5 changes q by
    < 0.1 rad/s in that time): both plants stop there, at the same sample, with the same reason."""
    sc = load_scenario(
        "paper", ["simulation.duration=0.2", "initial.eta=[1.5, 9.5, 9.5, 1.5, 0]", "initial.nu=[0, 0, 0, 10, 0]"]
    )
    res = {name: simulate(sc.with_overrides([f"plant.name={name}"])) for name in ("ode", "mujoco")}
    crossing = (math.pi / 2 - 1.5) / 10.0
    for r in res.values():
        assert not r.completed and r.failure["channel"] == "plant" and "pi/2" in r.failure["reason"]
        assert crossing <= r.failure["time"] <= crossing + 2 * sc.simulation.dt
        assert r.samples > 0
    assert res["mujoco"].failure["time"] == pytest.approx(res["ode"].failure["time"], abs=sc.simulation.dt)


def test_control_callback_loop_equals_builtin_loop():
    """A user's own mj_step loop with the callback installed runs the same closed loop."""
    sc = load_scenario("paper", SHORT)
    builtin = simulate(sc)
    model = load_model(sc)
    data = mjcb.initial_data(sc, model)
    with mjcb.ControlCallback(sc, model, data) as cb:
        for _ in range(sc.simulation.n_steps * sc.simulation.substeps):
            mujoco.mj_step(model, data)
    assert mujoco.get_mjcb_control() is None  # uninstalled
    assert cb.failure is None
    n = len(cb.log)
    assert n == builtin.samples - 1  # the last sample needs one more step
    eta = np.array([row[1] for row in cb.log])
    applied = np.array([row[4] for row in cb.log])
    # Same operations except data.time, which the user loop accumulates (~1e-13 s off k dt).
    np.testing.assert_allclose(eta, builtin["eta"][:n], atol=1e-9)
    np.testing.assert_allclose(applied, builtin["applied"][:n], atol=1e-6)


def test_control_callback_with_substeps_samples_at_the_control_period():
    sc = load_scenario("paper", SHORT + ["simulation.duration=0.5", "simulation.substeps=3"])
    builtin = simulate(sc)
    model = load_model(sc)
    data = mjcb.initial_data(sc, model)
    with mjcb.ControlCallback(sc, model, data) as cb:
        for _ in range(sc.simulation.n_steps * 3):
            mujoco.mj_step(model, data)
    times = np.array([row[0] for row in cb.log])
    np.testing.assert_allclose(np.diff(times), sc.simulation.dt, rtol=1e-9)
    np.testing.assert_allclose(np.array([row[1] for row in cb.log]), builtin["eta"][: len(cb.log)], atol=1e-9)


def test_cli_run_with_mujoco_plant(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "auv_mujoco.cli",
            "run",
            "--plant",
            "mujoco",
            "--json",
            "--no-progress",
            "--set",
            "simulation.duration=0.2",
            "--out",
            str(tmp_path / "r"),
        ],
        capture_output=True,
        text=True,
        check=False,
        cwd=tmp_path,  # the installed package, as a user's shell finds it (in the checkout, -m would import its own)
    )
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary["plant"] == "MujocoPlant" and summary["completed"] and summary["samples"] == 201


def test_callback_example_runs_headless():
    import pathlib

    script = pathlib.Path(__file__).resolve().parents[1] / "examples" / "mujoco_callback.py"
    out = subprocess.run(
        [sys.executable, str(script), "--duration", "0.3"], capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr
    assert "300 samples" in out.stdout


def test_blow_up_in_the_loop_is_recorded_and_saved(tmp_path):
    """A surge mass of 1e-3 kg (nonsense on purpose, the smallest the scenario accepts) sends the
    state off at once: the loop ends cleanly within two samples with a reason, and the partial
    results still save."""
    sc = load_scenario("paper", SHORT + ["vehicle.m=[1e-3, 17.5, 30, 22.5, 15]"])
    res = simulate(sc)
    assert not res.completed
    assert res.failure["time"] <= 2 * sc.simulation.dt + 1e-12
    assert res.failure["reason"]
    res.save(tmp_path / "r")
    assert (tmp_path / "r" / "summary.json").exists()
