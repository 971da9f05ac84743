"""The current on the paper's vehicle: a passive body at rest in the water drifts with it (closed form)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies.openloop import Inputs, run_openloop


@pytest.mark.parametrize("model", ["paper-5dof", "roll-constrained"])
def test_passive_body_drifts_with_the_current(model):
    """Water-relative velocity 0 at the start: the hull sees no flow at any later time, whatever the pitch
    does (theta(0) = 0.3 rad swings under the restoring moment), so p(t) = p(0) + V_c (cos b, sin b, 0) t."""
    V, beta, theta, psi, T, dt = 0.3, -0.8, 0.3, 0.5, 20.0, 0.01
    sc = load_scenario(
        "paper",
        [
            ("vehicle.model", model),
            ("disturbance.model", "none"),
            ("uncertainty.mode", "none"),
            ("current.speed", V),
            ("current.direction", beta),
            ("simulation.dt", dt),
            ("initial.eta", [1.0, 2.0, 3.0, theta, psi]),
        ],
    )
    ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
    vn, ve = V * math.cos(beta), V * math.sin(beta)
    nu0 = [ct * (cp * vn + sp * ve), -sp * vn + cp * ve, st * (cp * vn + sp * ve), 0.0, 0.0]
    sc = sc.with_overrides([("initial.nu", nu0)])
    res = run_openloop(sc, Inputs(t=np.array([0.0, T]), u=np.zeros((2, 3)), steps=np.array([int(T / dt), 0])))
    assert res.completed
    end = res.trajectory[-1]
    np.testing.assert_allclose(end[1:4], [1.0 + vn * T, 2.0 + ve * T, 3.0], atol=1e-9)
    assert abs(end[5] - theta) > 0.01  # the pitch did move


def test_current_pushes_a_held_vehicle_downstream():
    """With the vehicle at rest (absolute) the hull sees -nu_c: damping drags it toward the current's velocity."""
    sc = load_scenario(
        "paper",
        [
            ("disturbance.model", "none"),
            ("uncertainty.mode", "none"),
            ("current.speed", 0.5),
            ("current.direction", math.pi / 2),
            ("simulation.dt", 0.01),
        ],
    )
    res = run_openloop(sc, Inputs(t=np.array([0.0, 30.0]), u=np.zeros((2, 3)), steps=np.array([3000, 0])))
    end = res.trajectory[-1]
    assert end[2] - 9.5 > 0.5 * 0.5 * 30.0 - 5.0  # drifted east nearly at the current's speed
    assert end[8] == pytest.approx(0.5, abs=0.01)  # v -> V_c (heading north, current toward east)


def test_paper_mujoco_plant_refuses_a_current(run_cli, tmp_path):
    (tmp_path / "in.csv").write_text("t,tau_u,tau_q,tau_r\n0,0,0,0\n1,0,0,0\n")
    r = run_cli(
        "openloop",
        "--scenario",
        "paper",
        "--plant",
        "mujoco",
        "--set",
        "current.speed=0.3",
        "--inputs",
        str(tmp_path / "in.csv"),
        "--out",
        str(tmp_path / "o"),
    )
    assert r.returncode == 2 and "current.speed" in r.stderr
