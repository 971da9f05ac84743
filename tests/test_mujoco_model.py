"""The MJCF model: loads cleanly, agrees with the scenario, frames as documented."""

from __future__ import annotations

import math
import tomllib
from importlib import resources

import mujoco
import numpy as np
import pytest

from auv_mujoco.components.plants.mujoco_plant import (
    Hydrodynamics,
    load_model,
    model_path,
    qpos_qvel_from_eta_nu,
    rigid_totals,
)
from auv_mujoco.schema.scenario import load_scenario


@pytest.fixture(scope="module")
def paper():
    return load_scenario("paper")


@pytest.mark.parametrize("name", ["scene.xml", "auv.xml"])
def test_model_loads_and_steps_without_warnings(name, paper):
    model = mujoco.MjModel.from_xml_path(str(model_path(name)))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("initial").id)
    data.ctrl[:] = (50.0, 5.0, 5.0)
    for _ in range(200):
        mujoco.mj_step(model, data)
    # Any MuJoCo warning (bad qacc, instability, ...) is counted here.
    assert data.warning.number.tolist() == [0] * len(data.warning.number)
    assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()


def test_every_element_named():
    model = mujoco.MjModel.from_xml_path(str(model_path("scene.xml")))
    for kind, count in (
        (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom),
        (mujoco.mjtObj.mjOBJ_SITE, model.nsite),
        (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu),
        (mujoco.mjtObj.mjOBJ_CAMERA, model.ncam),
        (mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor),
        (mujoco.mjtObj.mjOBJ_LIGHT, model.nlight),
    ):
        names = [mujoco.mj_id2name(model, kind, i) for i in range(count)]
        assert all(names), (kind, names)
    for cam in ("chase", "overview"):
        model.camera(cam)


def test_xml_file_agrees_with_paper_toml():
    """The numbers written in auv.xml are those of models/paper.toml (read as TOML, not through our loader)."""
    raw = tomllib.loads(resources.files("auv_mujoco.models").joinpath("paper.toml").read_text())
    model = mujoco.MjModel.from_xml_path(str(model_path("scene.xml")))
    limits = raw["actuators"]["limits"]
    for i, name in enumerate(("tau_u", "tau_q", "tau_r")):
        assert model.actuator(name).ctrlrange.tolist() == [-limits[i], limits[i]]
        assert model.actuator_ctrllimited[i]
    assert model.opt.timestep == raw["simulation"]["dt"] / raw["simulation"]["substeps"]
    x, y, z, theta, psi = raw["initial"]["eta"]
    assert model.key("initial").qpos.tolist() == [x, y, z, psi, theta]
    # BG of the cob site: restoring = m g BG (rounded to 1 mm in the file)
    mass = model.body("auv").mass[0]
    assert model.site("cob").pos[2] == pytest.approx(raw["vehicle"]["restoring"] / (mass * 9.81), abs=5e-4)


def test_actuator_ranges_patched_from_the_scenario():
    sc = load_scenario("paper", ["actuators.limits=[120, 30, 45]", "simulation.substeps=4"])
    model = load_model(sc)
    assert model.actuator_ctrlrange.tolist() == [[-120, 120], [-30, 30], [-45, 45]]
    assert model.opt.timestep == sc.simulation.dt / 4


def test_qpos_is_ned():
    """Body x axis in the MJCF world (x north, y west, z up) is the NED R_z(psi) R_y(theta) e_x
    with y and z negated; the positions map the same way."""
    model = load_model()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    for _ in range(5):
        x, y, z, psi, th = rng.uniform(-1.2, 1.2, 5)
        data.qpos[:] = (x, y, z, psi, th)
        mujoco.mj_kinematics(model, data)
        body = model.body("auv").id
        ned_x = (math.cos(psi) * math.cos(th), math.sin(psi) * math.cos(th), -math.sin(th))
        np.testing.assert_allclose(data.xmat[body].reshape(3, 3)[:, 0], (ned_x[0], -ned_x[1], -ned_x[2]), atol=1e-12)
        np.testing.assert_allclose(data.xpos[body], (x, -y, -z), atol=1e-12)


def test_total_mass_matrix_is_table_2(paper):
    """After the added-mass callback, MuJoCo's mass matrix is J^T diag(m11, m22, m33, m44, m55, m66) J
    with Table 2's totals (computed here from J alone), so rigid body + added mass = the analytic plant's M."""
    model = load_model(paper)
    data = mujoco.MjData(model)
    hydro = Hydrodynamics(paper, model, data)
    m = paper.vehicle.m
    totals = np.diag([m[0], m[1], m[2], paper.plant.m44, m[3], m[4]])
    assert all(t > r for t, r in zip(np.diag(totals), rigid_totals(model)))  # the added mass is positive
    rng = np.random.default_rng(2)
    for _ in range(5):
        eta = rng.uniform(-1.0, 1.0, 5)
        qpos, qvel = qpos_qvel_from_eta_nu(eta, rng.uniform(-1, 1, 5))
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_forward(model, data)
        hydro(model, data)
        full = np.zeros((5, 5))
        mujoco.mj_fullM(model, data, full)
        _, _, _, psi, th = qpos
        cp, sp, ct, st = math.cos(psi), math.sin(psi), math.cos(th), math.sin(th)
        R = np.array([[cp * ct, -sp, cp * st], [sp * ct, cp, sp * st], [-st, 0, ct]])
        J = np.zeros((6, 5))
        J[:3, :3] = R.T
        J[3:, 3] = (-st, 0, ct)  # (p, q, r) per psi'
        J[3:, 4] = (0, 1, 0)  # per theta'
        np.testing.assert_allclose(full, J.T @ totals @ J, rtol=1e-12, atol=1e-12)
