"""Added mass above the rigid body's mass: the in-stage solve is stable and exact.

Added mass applied from the previous step's acceleration, f = -A a_prev,
makes a_k = (f_0 - A a_{k-1}) / M_RB, which diverges as (-A / M_RB)^k once
A > M_RB (the complaint of Gazebo and UUV Simulator users).  The plant
instead adds A to MuJoCo's mass matrix within each RK4 stage.  Closed forms
for a constant force against linear damping d with total mass m:
u(t) = F/d (1 - exp(-d t / m)), x(t) = F/d (t - m/d (1 - exp(-d t / m))).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from auv_mujoco.components.plants.mujoco_plant import MujocoPlant, rigid_totals
from auv_mujoco.schema.scenario import load_scenario

QUIET = ["disturbance.model=none", "uncertainty.mode=none"]


def _run(scenario, tau, seconds):
    plant = MujocoPlant(scenario)
    plant.reset(scenario.initial.eta, (0.0,) * 5)
    states = [plant.advance(tau, (0.0,) * 11) for _ in range(int(round(seconds / scenario.simulation.dt)))]
    return plant, states


def test_surge_with_added_mass_three_times_the_rigid_mass_matches_closed_form():
    sc = load_scenario("paper", QUIET + ["vehicle.m=[60, 60, 60, 22.5, 15]"])
    plant, states = _run(sc, (100.0, 0.0, 0.0), 20.0)
    m_rb = rigid_totals(plant.model)[0]
    m, d, F = 60.0, sc.vehicle.d[0], 100.0
    assert (m - m_rb) / m_rb >= 2.0
    x0 = sc.initial.eta[0]
    for s in states[::1000] + states[-1:]:
        t = s.t
        decay = math.exp(-d * t / m)
        # RK4 at h = 1 ms on a 2 s time constant: ~1e-13 relative; 1e-9 leaves room for round-off.
        assert s.nu[0] == pytest.approx(F / d * (1 - decay), rel=1e-9, abs=1e-12)
        assert s.eta[0] == pytest.approx(x0 + F / d * (t - m / d * (1 - decay)), rel=1e-9, abs=1e-12)
        # pure surge stays pure: no coupling term is excited
        assert max(abs(v) for v in s.nu[1:]) < 1e-12


def test_yaw_with_added_inertia_twelve_times_the_rigid_inertia_matches_closed_form():
    sc = load_scenario("paper", QUIET)
    plant, states = _run(sc, (0.0, 0.0, 20.0), 10.0)
    i_zz = rigid_totals(plant.model)[5]
    m66, d66 = sc.vehicle.m[4], sc.vehicle.d[4]
    assert (m66 - i_zz) / i_zz >= 2.0
    for s in states[::500] + states[-1:]:
        decay = math.exp(-d66 * s.t / m66)
        r = 20.0 / d66 * (1 - decay)
        psi = 20.0 / d66 * (s.t - m66 / d66 * (1 - decay))
        assert s.nu[4] == pytest.approx(r, rel=1e-9, abs=1e-12)
        assert s.eta[4] == pytest.approx(psi, rel=1e-9, abs=1e-12)


def test_lagged_added_mass_diverges_where_the_in_stage_solve_does_not():
    """The contrast case: the same surge, added mass from the last acceleration, blows up within 1 s."""
    sc = load_scenario("paper", QUIET + ["vehicle.m=[60, 60, 60, 22.5, 15]"])
    plant = MujocoPlant(sc)
    model, data = plant.model, plant.data
    added, damping, force = 60.0 - rigid_totals(model)[0], sc.vehicle.d[0], 100.0
    last = [0.0]

    def lagged(m, d):
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[0] = force - damping * d.qvel[0] - added * last[0]

    mujoco.mj_resetData(model, data)
    peak = 0.0
    mujoco.set_mjcb_control(lagged)
    try:
        for _ in range(1000):
            mujoco.mj_step(model, data)
            last[0] = float(data.qacc[0])
            peak = max(peak, abs(float(data.qvel[0])))
            if not np.isfinite(data.qvel).all() or peak > 1e6:
                break
    finally:
        mujoco.set_mjcb_control(None)
    # Exact: |u| < F/d = 3.33 m/s for ever; the lagged scheme grows like 3^k.
    assert peak > 1e3 * force / damping
