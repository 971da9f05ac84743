"""The actuator-limited settling estimate (auv_mujoco.studies.feasibility), against
numerical integration of the same single-axis models and against runs.

Tolerances: the closed forms against scipy's solve_ivp at rtol 1e-10 agree
to 1e-7 relative; the bang-bang turn time against a shooting solution of the
ODE to 1e-5 relative.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from auv_mujoco.engine.batch import RunSet, simulate_batch
from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import feasibility


@pytest.mark.parametrize("speed0", [0.0, 0.8, 5.0])
def test_coast_distance_is_the_integral_of_full_thrust(speed0):
    m, d, F = 27.5, 33.0, 203.6
    sol = solve_ivp(
        lambda t, s: [s[1], (F - d * s[1]) / m], (0, 3), [0.0, speed0], rtol=1e-10, atol=1e-12, dense_output=True
    )
    for T in (0.1, 0.7, 3.0):
        assert feasibility.coast_distance(T, speed0, m, d, F) == pytest.approx(sol.sol(T)[0], rel=1e-7)


def _angle_at_rest(t1, inertia, d, N, r0):
    """Integrate +N until t1, then -N until r = 0: (time, angle)."""
    first = solve_ivp(lambda t, s: [s[1], (N - d * s[1]) / inertia], (0, t1), [0.0, r0], rtol=1e-11, atol=1e-13)
    a1, r1 = first.y[0, -1], first.y[1, -1]
    if r1 <= 0.0:  # still turning the wrong way: nothing to brake
        return t1, a1
    stop = lambda t, s: s[1]  # noqa: E731
    stop.terminal, stop.direction = True, -1
    second = solve_ivp(
        lambda t, s: [s[1], (-N - d * s[1]) / inertia], (0, 100), [a1, r1], events=stop, rtol=1e-11, atol=1e-13
    )
    return t1 + second.t_events[0][0], second.y_events[0][0][0]


@pytest.mark.parametrize("angle,r0", [(0.5, 0.0), (2.0, 0.0), (3.0, -0.5), (1.0, 0.4)])
def test_turn_time_matches_a_shooting_solution_of_the_bang_bang_turn(angle, r0):
    inertia, d, N = 16.5, 22.0, 242.0
    t1 = brentq(lambda t: _angle_at_rest(t, inertia, d, N, r0)[1] - angle, 1e-6, 10.0, xtol=1e-12)
    expected, _ = _angle_at_rest(t1, inertia, d, N, r0)
    assert feasibility.turn_time(angle, r0, inertia, d, N) == pytest.approx(expected, rel=1e-5)


def test_turn_time_without_damping_is_the_double_integrator_time():
    inertia, N, angle = 15.0, 240.0, 0.8
    # d = 1e-3 changes the time by O(d T / inertia) ~ 3e-5 relative
    assert feasibility.turn_time(angle, 0.0, inertia, 1e-3, N) == pytest.approx(
        2.0 * math.sqrt(angle * inertia / N), rel=1e-4
    )


def test_estimate_grows_with_distance_and_vanishes_on_the_path():
    sc = load_scenario(None, ["simulation.duration=20"])
    ref = sc.reference.sample(0.0)
    tangent = np.array(ref.dp) / np.linalg.norm(ref.dp)
    psi = math.atan2(tangent[1], tangent[0])
    theta = -math.atan2(tangent[2], math.hypot(tangent[0], tangent[1]))
    normal = np.cross(tangent, [0.0, 0.0, 1.0])
    normal /= np.linalg.norm(normal)
    eta0 = [[*(np.array(ref.p) + k * normal), theta, psi] for k in (0.0, 1.0, 2.0, 4.0)]
    est = feasibility.settling_estimates(sc, eta0, np.zeros((4, 5)))
    assert est[0] <= 0.01  # on p_h, heading along the path: settled at once
    assert np.all(np.diff(est) > 0)


def test_no_run_of_the_controller_settles_faster_than_its_estimate():
    # the estimate leaves out every coupling and limit but the torques: the real loop is slower
    from auv_mujoco.studies import montecarlo as mc

    sc = load_scenario(None, ["simulation.duration=20"])
    runs = mc.draw_runs(sc, 6, mc.parse_draws(["position=3", "yaw=1"]), seed=7)
    batch = simulate_batch(sc, RunSet(runs.eta0, runs.nu0, runs.seed, runs.phase, runs.index), log_every=None)
    est = feasibility.settling_estimates(sc, runs.eta0, runs.nu0)
    for s, e in zip(batch.summaries, est):
        t = s["distance_to_reference"]["settling_time"]
        assert t is None or t >= e


def test_a_start_facing_away_needs_at_least_the_half_turn():
    # 3 m behind p_h on the path, nose pointing back along it: whether it turns first or reverses
    # along the path and turns at the end, the yaw turns through pi
    sc = load_scenario(None, ["simulation.duration=20"])
    ref = sc.reference.sample(0.0)
    tangent = np.array(ref.dp) / np.linalg.norm(ref.dp)
    psi = math.atan2(tangent[1], tangent[0])
    start = np.array(ref.p) - 3.0 * tangent
    est = feasibility.settling_estimates(sc, [[*start, 0.0, psi + math.pi]], np.zeros((1, 5)))[0]
    m66, d66 = sc.vehicle.m[4] * (1 + sc.uncertainty.delta), sc.vehicle.d[4] * (1 + sc.uncertainty.delta)
    half_turn = feasibility.turn_time(math.pi - sc.metrics.settle_band[2], 0.0, m66, d66, sc.actuators.limits[2] + 2.0)
    assert est >= half_turn - 1e-9
