"""REMUS 100 on the MuJoCo plant (MuJoCo's free-body dynamics, added mass in the mass matrix, the
hydrodynamics applied) against the analytic plant: the same equations, so <= 1e-6 m over 60 s."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies.openloop import Inputs, run_openloop

DEG = math.pi / 180


def both(overrides, segments, dt=0.01):
    t = [0.0] + [s[0] for s in segments]
    u = np.array([s[1] for s in segments] + [segments[-1][1]])
    steps = np.append(np.rint(np.diff(t) / dt), 0).astype(np.int64)
    out = []
    for plant in ("ode", "mujoco"):
        sc = load_scenario("remus100", [("simulation.dt", dt), ("plant.name", plant)] + list(overrides))
        res = run_openloop(sc, Inputs(t=np.array(t), u=u, steps=steps))
        assert res.completed, res.failure
        out.append(res)
    assert out[1].plant == "RemusMujocoPlant"
    return out[0].trajectory, out[1].trajectory


@pytest.mark.parametrize(
    "name, overrides, segments",
    [
        ("step test", [], [(30.0, (5 * DEG, -5 * DEG, 1525.0)), (60.0, (5 * DEG, 0.0, 1525.0))]),
        (
            "current, rolled start, reversing",
            [
                ("current.speed", 0.5),
                ("current.direction", 1.0),
                ("initial.roll", [0.3, 0.1]),
                ("initial.eta", [0, 0, 5, 0.2, 2.0]),
                ("initial.nu", [1.0, 0.1, 0, 0.05, 0]),
            ],
            [(20.0, (-8 * DEG, 6 * DEG, 1200.0)), (40.0, (10 * DEG, -10 * DEG, -500.0)), (60.0, (0.0, 3 * DEG, 800.0))],
        ),
        # under way; a start at rest in a following current: test_plants_agree_at_rest_water_from_astern
        (
            "sheared current, ideal actuators",
            [
                ("current.speed", 0.4),
                ("current.profile_depths", [0.0, 30.0]),
                ("current.profile_factors", [1.0, 0.2]),
                ("actuators.dynamics", "ideal"),
                ("initial.nu", [1.0, 0, 0, 0, 0]),
                ("initial.eta", [0, 0, 2.0, 0, 0]),
            ],
            [(60.0, (3 * DEG, 8 * DEG, 1400.0))],
        ),
    ],
)
def test_plants_agree(name, overrides, segments):
    a, b = both(overrides, segments)
    np.testing.assert_allclose(b[:, 1:4], a[:, 1:4], atol=1e-6, err_msg=name)
    np.testing.assert_allclose(b[:, 4:13], a[:, 4:13], atol=1e-7, err_msg=name)
    assert np.ptp(a[:, 1:4], axis=0).max() > 20.0  # it went somewhere


def test_mujoco_mass_matrix_is_rigid_body_plus_added_mass():
    """MuJoCo's own rigid body from the patched MJCF is M_RB of the model (CG 2 cm below the CO)."""
    import mujoco

    from auv_mujoco.components.plants.remus_mujoco import load_model

    sc = load_scenario("remus100")
    model, vm = load_model(sc)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    M = np.zeros((6, 6))
    for i in range(6):  # data.M: the dense lower triangle of one free body, row by row
        for j in range(i + 1):
            M[i, j] = M[j, i] = data.M[model.M_rowadr[i] + j]
    F = np.diag([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])  # qvel = F nu at identity attitude
    np.testing.assert_allclose(F @ M @ F, vm.MRB, atol=1e-9)


@pytest.mark.parametrize("speed", [0.4, 0.5])
@pytest.mark.parametrize("w0", [0.0, -0.0])
def test_plants_agree_at_rest_water_from_astern(speed, w0):
    """At rest, heading north, the water flowing north: u_r < 0 and w_r = 0, where PVS's angle of attack
    atan2(w_r, u_r) is +pi for w_r = +0.0 and -pi for w_r = -0.0 (models/remus100/README.md).  The MuJoCo
    plant's frame flip gave w = -0.0 (the plants ended 16 cm apart at 0.4 m/s, 22 cm at 0.5 m/s); a -0.0
    given as w(0) is the +0.0 of both plants."""
    overrides = [("current.speed", speed), ("current.direction", 0.0), ("initial.nu", [0.0, 0.0, w0, 0.0, 0.0])]
    a, b = both(overrides, [(60.0, (5 * DEG, -5 * DEG, 1525.0))])
    assert a[-1, 0] == pytest.approx(60.0)
    np.testing.assert_allclose(b[:, 1:4], a[:, 1:4], atol=1e-6)
    assert np.ptp(a[:, 1:4], axis=0).max() > 20.0  # it went somewhere


def test_ned_state_zero_is_positive_zero():
    """MuJoCo's state at rest, level (qvel = +0.0): every NED entry is +0.0, as in the analytic plant."""
    from auv_mujoco.components.plants.remus_mujoco import ned_state

    s = np.full(15, np.nan)
    ned_state(np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), np.zeros(6), np.zeros(3), s)
    assert np.array_equal(s, np.zeros(15)) and not np.signbit(s).any(), s
