"""The earliest arrival on p_h found by ``auv_mujoco/engine/reachability.py``, checked against independent computations.

* On a straight line, a start behind p_h on it and aligned with it can only
  catch up in surge: the minimum time is that of the bang-bang surge
  m11 u' = +-F - d11 u with one switch (Pontryagin, real eigenvalue),
  computed here in closed form and by root-finding.  The search's time must
  lie within 0.1 s of it: no earlier (nothing beats the optimum by more than
  the tolerances allow), and not much later (the search finds it).
* A found trajectory is a witness: its commands, integrated again by
  ``scipy.integrate.solve_ivp`` on an implementation of Eqs (4)-(5) written
  here, arrive on p_h within the tolerances and keep the path limits.
* The command's contract: bad search parameters and a vehicle it cannot
  search for are exit 2 before anything runs; its outputs.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from auv_mujoco.cli.main import main
from auv_mujoco.engine.reachability import ReachParams, ReachProblem
from auv_mujoco.schema.scenario import load_scenario

LINE = [
    ("reference.x", {"offset": 0.0, "rate": 0.5, "terms": []}),
    ("reference.y", {"offset": 0.0, "rate": 0.0, "terms": []}),
    ("reference.z", {"offset": 10.0, "rate": 0.0, "terms": []}),
    ("uncertainty.delta", 0.0),
]
M = (25.0, 17.5, 30.0, 22.5, 15.0)
D = (30.0, 30.0, 30.0, 20.0, 20.0)
G = 5.0


def surge_minimum_time(gap, speed, mass=M[0], damping=D[0], force=200.0):
    """Shortest time from rest ``gap`` m behind a point moving at ``speed`` to its position and speed:
    +F until t1, then -F until u = speed (closed-form first-order phases), t1 by root-finding."""
    steady, tau = force / damping, mass / damping

    def phases(t1):
        u1 = steady * -math.expm1(-t1 / tau)
        x1 = steady * t1 - steady * tau * -math.expm1(-t1 / tau)
        t2 = tau * math.log((u1 + steady) / (speed + steady))
        x2 = -steady * t2 + (u1 + steady) * tau * -math.expm1(-t2 / tau)
        return t1 + t2, x1 + x2

    def miss(t1):  # the vehicle's distance covered minus the point's, at u = speed
        total, covered = phases(t1)
        return covered - (gap + speed * total)

    t1_low = tau * math.log(steady / (steady - speed)) + 1e-9  # u1 must exceed the final speed
    t1 = brentq(miss, t1_low, 10.0, xtol=1e-12)
    return phases(t1)[0]


def surge_minimum_time_capped(gap, speed, cap, mass=M[0], damping=D[0], force=200.0):
    """The same with |u| <= cap: +F up to the cap, hold it (cruise), -F down to ``speed``; the cruise's
    length from the distance (None where the cap does not bind: the bang-bang time then)."""
    steady, tau = force / damping, mass / damping
    t_up = tau * math.log(steady / (steady - cap))
    x_up = steady * t_up - steady * tau * -math.expm1(-t_up / tau)
    t_down = tau * math.log((cap + steady) / (speed + steady))
    x_down = -steady * t_down + (cap + steady) * tau * -math.expm1(-t_down / tau)
    cruise = (gap + speed * (t_up + t_down) - x_up - x_down) / (cap - speed)
    return None if cruise < 0.0 else t_up + cruise + t_down


@pytest.mark.parametrize("gap", [1.0, 3.0])
def test_catching_up_in_surge_takes_the_bang_bang_time(gap):
    scenario = load_scenario(None, LINE)
    problem = ReachProblem(scenario, ReachParams(restarts=2, speed_limits=False))
    exact = surge_minimum_time(gap, 0.5)
    found = problem.earliest([-gap, 0.0, 10.0, 0.0, 0.0], [0.0] * 5)
    # tolerances of 0.05 m and 0.05 m/s shorten the optimum by a few hundredths of a second at most;
    # held commands on 12 intervals lengthen it by less than one interval's share
    assert abs(found.time - exact) <= 0.1, (found.time, exact)


@pytest.mark.parametrize("gap", [3.0, 5.0])
def test_with_the_surge_limit_it_is_between_the_free_and_the_straight_capped_optimum(gap):
    """|u| <= 3 m/s binds on these gaps.  Going straight, the optimum then cruises at the cap; the search
    may do better by swinging the yaw (sway is not limited, and carries the hull along the line while u
    is at the cap), but never better than the uncapped optimum."""
    scenario = load_scenario(None, LINE)
    problem = ReachProblem(scenario, ReachParams(restarts=2))
    straight = surge_minimum_time_capped(gap, 0.5, 3.0)
    assert straight is not None  # the cap binds on this gap: the cruise is part of the straight optimum
    found = problem.earliest([-gap, 0.0, 10.0, 0.0, 0.0], [0.0] * 5)
    assert surge_minimum_time(gap, 0.5) - 0.05 <= found.time <= straight + 0.1, found.time


def paper_rates(t, s, tau):
    """Eqs (4)-(5) of the paper, written out here independently of auv_mujoco.core.vehicle."""
    x, y, z, theta, psi, u, v, w, q, r = s
    m11, m22, m33, m55, m66 = M
    d11, d22, d33, d55, d66 = D
    c, sn = math.cos, math.sin
    return [
        u * c(psi) * c(theta) - v * sn(psi) + w * sn(theta) * c(psi),
        u * sn(psi) * c(theta) + v * c(psi) + w * sn(theta) * sn(psi),
        -u * sn(theta) + w * c(theta),
        q,
        r / c(theta),
        (tau[0] + m22 * v * r - m33 * w * q - d11 * u) / m11,
        (-m11 * u * r - d22 * v) / m22,
        (m11 * u * q - d33 * w) / m33,
        (tau[1] - G * sn(theta) - d55 * q + (m33 - m11) * u * w) / m55,
        (tau[2] - d66 * r + (m11 - m22) * u * v) / m66,
    ]


def test_a_found_trajectory_arrives_when_integrated_again():
    scenario = load_scenario(None, [("uncertainty.delta", 0.0)])
    params = ReachParams(restarts=4)
    problem = ReachProblem(scenario, params)
    eta0, nu0 = [-1.0, 11.5, 8.5, 0.1, 1.0], [0.2, 0.0, 0.0, 0.0, 0.0]  # behind, off the path, turned 1 rad
    found = problem.earliest(eta0, nu0)
    assert math.isfinite(found.time) and found.error <= 1.0
    assert np.all(np.abs(found.commands) <= np.array(scenario.actuators.limits) + 1e-9)
    state = np.array(eta0 + nu0, float)
    step = found.time / params.knots
    peaks = np.zeros(3)
    for k, tau in enumerate(found.commands):
        sol = solve_ivp(
            paper_rates, (k * step, (k + 1) * step), state, args=(tau,), rtol=1e-10, atol=1e-10, dense_output=True
        )
        dense = sol.sol(np.linspace(k * step, (k + 1) * step, 50))
        peaks = np.maximum(peaks, [np.max(np.abs(dense[3])), np.max(np.abs(dense[5])), np.max(np.abs(dense[8:10]))])
        state = sol.y[:, -1]
    row = scenario.reference.series(np.array([found.time]))[0]
    p, v = np.asarray(row[0]), np.asarray(row[1])
    x, y, z, theta, psi, u, sway, heave, q, r = state
    velocity = [
        u * math.cos(psi) * math.cos(theta) - sway * math.sin(psi) + heave * math.sin(theta) * math.cos(psi),
        u * math.sin(psi) * math.cos(theta) + sway * math.cos(psi) + heave * math.sin(theta) * math.sin(psi),
        -u * math.sin(theta) + heave * math.cos(theta),
    ]
    slack = 1e-3  # the search's RK4 (6 steps an interval) against solve_ivp at 1e-10
    assert np.linalg.norm(state[:3] - p) <= math.sqrt(3) * params.position_tol + slack
    assert np.max(np.abs(np.array(velocity) - v)) <= params.velocity_tol + slack
    assert max(abs(q), abs(r)) <= params.rate_tol + slack
    assert abs(theta + math.atan2(v[2], math.hypot(v[0], v[1]))) <= params.angle_tol + slack
    assert abs((psi - math.atan2(v[1], v[0]) + math.pi) % (2 * math.pi) - math.pi) <= params.angle_tol + slack
    assert peaks[0] <= params.pitch_limit + params.limit_tol + slack
    assert max(peaks[1:]) <= 3.0 + params.limit_tol + slack  # the controller's alpha_limits


def test_a_shorter_horizon_than_the_optimum_is_not_reached():
    scenario = load_scenario(None, LINE)
    problem = ReachProblem(scenario, ReachParams())
    exact = surge_minimum_time(3.0, 0.5)
    state0 = np.array([-3.0, 0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    rng = np.random.default_rng(1)
    for x0 in [np.ones(36)] + [rng.uniform(-1, 1, 36) for _ in range(3)]:
        _, err = problem.solve(state0, 0.8 * exact, x0)
        assert err > 1.0


def test_bad_search_parameters_and_vehicles_exit_2_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["reach", "--runs", "2", "--reach", "knots=1", "--out", str(out)]) == 2
    assert "reach.knots" in capsys.readouterr().err
    assert main(["reach", "--runs", "2", "--reach", "speed_limit=false", "--out", str(out)]) == 2
    assert "speed_limits" in capsys.readouterr().err  # the nearest valid name
    assert main(["reach", "--runs", "2", "--reach", "knots", "--out", str(out)]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err
    assert main(["reach", "--runs", "2", "--scenario", "remus100-tracking", "--out", str(out)]) == 2
    assert "vehicle.model" in capsys.readouterr().err
    # reach writes no logs.npz: --log-every is not one of its options (it was accepted and ignored)
    with pytest.raises(SystemExit) as stop:  # argparse's own error
        main(["reach", "--runs", "2", "--log-every", "5", "--out", str(out)])
    assert stop.value.code == 2
    assert "--log-every" in capsys.readouterr().err
    assert not out.exists()


def test_reach_writes_its_table_report_and_figure(tmp_path, capsys):
    out = tmp_path / "reach"
    argv = ["reach", "--runs", "2", "--workers", "1", "--seed", "3", "--set", "simulation.duration=8"]
    argv += ["--reach", "restarts=2", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "manifest.json",
        "reach.csv",
        "reach.json",
        "reach.md",
        "reach.png",
    ]
    report = json.loads((out / "reach.json").read_text())
    assert report["stats"]["runs"] == 2 and report["study"]["reach"]["restarts"] == 2
    header = (out / "reach.csv").read_text().splitlines()[0].split(",")
    for column in ("earliest_arrival", "estimate_from_below", "controller_settling"):
        assert column in header
    assert "earliest arrival found" in (out / "reach.md").read_text()


def test_the_jacobian_is_the_forward_difference_of_flights_from_zero():
    """Each column integrates only from its interval on (the flight before it is kept); that must give
    the forward differences of whole flights bit for bit, and agree with central differences."""
    scenario = load_scenario(None, [("uncertainty.delta", 0.0)])
    problem = ReachProblem(scenario, ReachParams())
    rng = np.random.default_rng(7)
    for _ in range(3):
        state0 = np.concatenate([[1.0, 11.0, 9.0], rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.3, 0.3, 5)])
        args = problem._arguments(state0, float(rng.uniform(1.5, 4.0)))
        x = rng.uniform(-0.4, 0.4, 36)  # moderate commands: full ones pitch the hull over, where f'' is huge
        x[5] = 1.0  # at the bound the step goes backwards
        jac = problem.jacobian(x, args)
        base = problem.residuals(x, args)
        for col in range(36):
            step = -1e-6 if col == 5 else 1e-6
            moved = x.copy()
            moved[col] += step
            assert np.array_equal(jac[:, col], (problem.residuals(moved, args) - base) / step)
            if col != 5:
                h = 1e-6
                up, down = x.copy(), x.copy()
                up[col] += h
                down[col] -= h
                central = (problem.residuals(up, args) - problem.residuals(down, args)) / (2 * h)
                # the forward difference's truncation, ~5e-7 |f''|, stays below 0.1 % of the largest entry in the
                # curved first pitch columns (central differences converge to 4 digits for h in 1e-7..1e-5)
                scale = np.max(np.abs(central[:10]))
                assert np.allclose(jac[:10, col], central[:10], rtol=1e-2, atol=1e-3 * scale)


@pytest.mark.parametrize("speed_limits", [False, True])
def test_the_start_counts_only_the_limits_it_already_exceeds(speed_limits):
    """ReachProblem.start_limits and start_excess (limits_from_start): a limit the start exceeds is held at the
    start's own value and its excess, scaled by limit_tol, is what the start holds beyond it; any other limit is
    the problem's, excess 0, an infinite one (no speed limits) included (inf - inf would be nan).  Checked against
    the start's |theta|, |u|, max(|q|, |r|) read off the state directly."""
    scenario = load_scenario("paper")
    problem = ReachProblem(scenario, ReachParams(speed_limits=speed_limits))
    limits = np.array(problem.path_limits, float)
    assert np.all(np.isinf(limits[1:])) != speed_limits
    state = np.array([1.0, 12.0, 11.0, 1.5 * limits[0], 1.0, 4.0, 0.1, 0.0, -9.0, 2.0])  # beyond pitch and rates
    peaks = np.array([abs(state[3]), abs(state[5]), max(abs(state[8]), abs(state[9]))])
    np.testing.assert_array_equal(problem.start_limits(state), limits)  # not from the start: the problem's own
    np.testing.assert_array_equal(problem.start_excess(state), np.zeros(3))
    problem.limits_from_start = True
    held = problem.start_limits(state)
    excess = problem.start_excess(state)
    tol = problem.params.limit_tol
    for k in range(3):
        if peaks[k] > limits[k]:
            assert held[k] == peaks[k] and excess[k] == pytest.approx((peaks[k] - limits[k]) / tol, rel=1e-12)
        else:
            assert held[k] == limits[k] and excess[k] == 0.0
    assert np.all(np.isfinite(excess)) and excess[0] > 0.0
