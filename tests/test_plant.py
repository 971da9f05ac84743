"""The analytic plant: Eqs (4)-(5) by fixed-step RK4 against solve_ivp.

The reference right-hand side is written here from the paper's (2), (4) and
(5) with numpy (J(eta) as a matrix, M, C(nu), D as matrices), independently
of ``auv_mujoco.core.vehicle``; the parameters are the scenario's with Eq. (8)'s
uncertainty m(1+Dm), d(1+Dd), G(1+Dg).  Torques are piecewise constant
(changed every second, held in between: the plant's zero-order hold), so
solve_ivp integrates each hold interval separately.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from auv_mujoco.base.errors import SimulationFailure
from auv_mujoco.components.plants.ode import AnalyticPlant
from auv_mujoco.components.uncertainty import UncertaintyStream


def omega_paper(t):
    # Section V with NOTES 5's surge term
    return np.array(
        [
            3 + 0.3 * math.cos(t) * math.cos(0.4 * t) - 0.3 * math.sin(0.3 * t) * math.cos(0.8 * t),
            0.04 * math.cos(0.1 * t),
            0.04 * math.sin(0.1 * t),
            2 * math.sin(0.8 * t) * math.cos(0.2 * t),
            2 * math.sin(0.6 * t) * math.cos(0.4 * t),
        ]
    )


def reference_rhs(scenario, delta, tau):
    m = np.array(scenario.vehicle.m) * (1 + np.asarray(delta[:5]))
    d = np.array(scenario.vehicle.d) * (1 + np.asarray(delta[5:10]))
    G = scenario.vehicle.restoring * (1 + delta[10])
    M = np.diag(m)
    D = np.diag(d)
    m11, m22, m33, m55, m66 = m
    tau5 = np.array([tau[0], 0.0, 0.0, tau[1], tau[2]])

    def f(t, s):
        x, y, z, th, ps, u, v, w, q, r = s
        J = np.array(
            [
                [math.cos(ps) * math.cos(th), -math.sin(ps), math.sin(th) * math.cos(ps), 0, 0],
                [math.sin(ps) * math.cos(th), math.cos(ps), math.sin(th) * math.sin(ps), 0, 0],
                [-math.sin(th), 0, math.cos(th), 0, 0],
                [0, 0, 0, 1, 0],
                [0, 0, 0, 0, 1 / math.cos(th)],
            ]
        )
        # Eq. (2)'s C(nu) as printed disagrees with (5) in rows 3-5; (5) is the model the
        # paper (and NOTES) uses, written here as C(nu) nu row by row:
        Cnu = np.array(
            [-m22 * v * r + m33 * w * q, m11 * u * r, -m11 * u * q, -(m33 - m11) * u * w, -(m11 - m22) * u * v]
        )
        g = np.array([0, 0, 0, G * math.sin(th), 0])
        nu = np.array([u, v, w, q, r])
        nudot = np.linalg.solve(M, tau5 + omega_paper(t) - Cnu - D @ nu - g)
        return np.concatenate([J @ nu, nudot])

    return f


TORQUES = [
    (60, 4, 3),
    (-20, -2, 6),
    (100, 1, -5),
    (0, 3, 0),
    (150, -4, -2),
    (40, 2, 8),
    (-60, 0, -8),
    (80, 5, 1),
    (20, -3, 4),
    (120, 2, -6),
]  # N, N m, N m for each second


@pytest.mark.parametrize("mode", ["constant", "none"])
def test_rk4_plant_matches_solve_ivp(paper, mode):
    sc = paper.with_overrides([f'uncertainty.mode="{mode}"', 'disturbance.model="paper"'])
    plant = AnalyticPlant(sc)
    delta = UncertaintyStream(mode, sc.uncertainty.delta, 0).draw(0)
    eta0 = (1.5, 9.5, 9.5, 0.1, 0.3)
    nu0 = (0.5, 0.0, 0.0, 0.0, 0.0)
    plant.reset(eta0, nu0)
    dt = sc.simulation.dt
    per_second = int(round(1.0 / dt))
    s = np.array(eta0 + nu0)
    worst_pos = 0.0
    worst_state = 0.0
    for sec, tau in enumerate(TORQUES):
        for _ in range(per_second):
            state = plant.advance(tau, delta)
        sol = solve_ivp(reference_rhs(sc, delta, tau), (sec, sec + 1.0), s, method="DOP853", rtol=1e-12, atol=1e-12)
        s = sol.y[:, -1]
        got = np.array(state.eta + state.nu)
        worst_pos = max(worst_pos, np.max(np.abs(got[:3] - s[:3])))
        worst_state = max(worst_state, np.max(np.abs(got - s)))
        assert math.isclose(state.t, sec + 1.0, rel_tol=0, abs_tol=1e-12)
    # RK4 at 1 ms: global error ~ C h^4, ~1e-13 m on this slow vehicle; DOP853 at 1e-12 tolerances
    # is of the same order.
    # The 1e-6 m requirement leaves room for neither to be the limit; a wrong sign or
    # coefficient in (4)/(5) gives errors of centimetres to metres over 10 s.
    print(f"max |RK4 - solve_ivp|: position {worst_pos:.2e} m, state {worst_state:.2e}")
    assert worst_pos <= 1e-6, worst_pos
    assert worst_state <= 1e-6, worst_state
    assert abs(s[3]) > 0.05 and abs(s[4]) > 0.5, "the run must pitch and yaw to exercise every term"


def test_substeps_converge_to_the_same_trajectory(paper):
    # Halving the RK4 step changes the state by ~1/16 of RK4's error: both agree to 1e-9 m.
    out = []
    for sub in (1, 2):
        sc = paper.with_overrides([f"simulation.substeps={sub}"])
        plant = AnalyticPlant(sc)
        plant.reset((1.5, 9.5, 9.5, 0.1, 0.3), (0.5, 0, 0, 0, 0))
        for _ in range(2000):
            st = plant.advance((60.0, 4.0, 3.0), (0.1,) * 11)
        out.append(np.array(st.eta + st.nu))
    assert np.max(np.abs(out[0] - out[1])) < 1e-9


def test_plant_reports_pitch_singularity(paper):
    # theta reaching pi/2 (Assumption 4, where kinematics (4) is singular) is a failure of channel
    # "plant", not an exception or a silent NaN.
    plant = AnalyticPlant(paper)
    plant.reset((0, 0, 0, 1.55, 0), (0, 0, 0, 5.0, 0))
    with pytest.raises(SimulationFailure) as info:
        for _ in range(1000):
            plant.advance((0.0, 0.0, 0.0), (0.0,) * 11)
    assert info.value.channel == "plant"


@pytest.mark.parametrize("restoring", [0.0, 5.0])
def test_energy_is_conserved_without_damping_and_inputs(paper, restoring):
    # An invariant of (5), derived here: with D = 0, tau = 0, omega = 0 the Coriolis terms do no
    # work (sum m_i nu_i nu_i' = 0 term by term) and the restoring moment -G sin(theta) is
    # -dV/dtheta with V = G (1 - cos(theta)), theta' = q.  So E = sum m_i nu_i^2 / 2 + V is constant;
    # RK4 at 1 ms over 10 s keeps it to ~1e-12 relative: tolerance 1e-9.
    sc = paper.with_overrides(
        [
            "vehicle.d=[0, 0, 0, 0, 0]",
            f"vehicle.restoring={restoring}",
            'disturbance.model="none"',
            'uncertainty.mode="none"',
        ]
    )
    plant = AnalyticPlant(sc)
    m = np.array(sc.vehicle.m)
    state = plant.reset((0, 0, 0, 0.3, 0), (0.5, 0.1, 0.0, 0.05, 0.25))  # stays within |theta| < 1.2

    def energy(st):
        return 0.5 * float(np.dot(m, np.square(st.nu))) + restoring * (1 - math.cos(st.eta[3]))

    e0 = energy(state)
    worst = 0.0
    for _ in range(10):
        for _ in range(1000):
            state = plant.advance((0.0, 0.0, 0.0), (0.0,) * 11)
        worst = max(worst, abs(energy(state) - e0) / e0)
    assert worst <= 1e-9, worst
    assert abs(state.eta[3] - 0.3) > 1e-3  # it moved


def test_advance_many_equals_one_plant_at_a_time(paper):
    # N plants by one sampling period in one compiled call (vector environments) against N
    # AnalyticPlant.advance calls: the same compiled RK4 on the same inputs, so equal to the bit
    from auv_mujoco.components.plants.ode import OK, advance_many, plant_kernel

    rng = np.random.default_rng(7)
    n = 4
    states = np.column_stack(
        [rng.uniform(0, 10, (n, 3)), rng.uniform(-0.3, 0.3, (n, 2)), rng.uniform(-0.5, 0.5, (n, 5))]
    )
    taus = rng.uniform(-100, 100, (n, 3))
    deltas = rng.uniform(0, 0.2, (n, 11))
    phases = rng.uniform(0, 6, n)
    expected = []
    for r in range(n):
        sc = paper.with_overrides([("disturbance.phase", float(phases[r]))])
        plant = AnalyticPlant(sc)
        plant.reset(states[r, :5], states[r, 5:], 0.0)
        for _ in range(3):  # to sample k = 3
            plant.advance((0.0, 0.0, 0.0), (0.0,) * 11)
        st = plant.advance(tuple(taus[r]), tuple(deltas[r]))
        expected.append(st.eta + st.nu)
    batch = states.copy()
    zero_tau, zero_delta, codes = np.zeros((n, 3)), np.zeros((n, 11)), np.zeros(n, dtype=np.int64)
    pp = plant_kernel(paper)
    for k in range(3):
        advance_many(pp, batch, 0.0, k, zero_tau, zero_delta, phases, codes)
    advance_many(pp, batch, 0.0, 3, taus, deltas, phases, codes)
    assert (codes == OK).all()
    np.testing.assert_array_equal(batch, np.array(expected))
