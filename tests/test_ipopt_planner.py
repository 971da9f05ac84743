"""The capture's IPOPT planner (auv_mujoco/engine/ipopt_planner.py, issue 28): its model hull, reference and
handover LOS errors, written a second time in CasADi, are the compiled ones' (reachability's RK4 flight,
core.reference, reachability.handover_los) on random states and commands, to 1e-10; its plan respects the
actuator limits and passes ReachProblem's own check.  Skipped where casadi is not installed (an optional
extra, [ipopt])."""

from __future__ import annotations

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

from auv_mujoco.core.reference import reference_sample  # noqa: E402
from auv_mujoco.engine.capture import capture_problem  # noqa: E402
from auv_mujoco.engine.ipopt_planner import (  # noqa: E402
    casadi_handover_los,
    casadi_reference,
    casadi_rhs,
    casadi_rk4,
)
from auv_mujoco.engine.reachability import arrival_intervals, handover_los  # noqa: E402
from auv_mujoco.engine.simulation import make_controller  # noqa: E402
from auv_mujoco.schema.scenario import load_scenario  # noqa: E402

START = ("initial.eta", [1.0, 12.0, 11.0, 0.1, 1.0])  # tests/test_capture_planner.py's start


@pytest.fixture(scope="module")
def problem():
    scenario = load_scenario("paper", [START])
    pr = capture_problem(scenario, make_controller(scenario))
    pr.turn_origin = float(scenario.initial.eta[4])
    return pr


def random_states(rng, n):
    """Random states within the hull's envelope: positions near the path, |theta| < 1.3, speeds up to 3."""
    s = np.empty((n, 10))
    s[:, :3] = rng.uniform(-3.0, 13.0, (n, 3))
    s[:, 3] = rng.uniform(-1.3, 1.3, n)
    s[:, 4] = rng.uniform(-4.0, 4.0, n)
    s[:, 5:8] = rng.uniform(-3.0, 3.0, (n, 3))
    s[:, 8:] = rng.uniform(-3.0, 3.0, (n, 2))
    return s


def test_the_casadi_interval_is_the_compiled_flight(problem):
    """One command interval of 6 RK4 steps, CasADi against reachability.arrival_intervals (the compiled
    planner's and ReachProblem's flight): equal to 1e-10 (a relative 1e-12 of the state's size: rounding)."""
    p = problem.params
    x, tau, h = ca.SX.sym("x", 10), ca.SX.sym("tau", 3), ca.SX.sym("h")
    f = ca.Function("rate", [x, tau], [casadi_rhs(ca, x, tau, problem.m, problem.d, problem.G)])
    s = x
    for _ in range(p.substeps):
        s = casadi_rk4(ca, f, s, tau, h)
    interval = ca.Function("interval", [x, tau, h], [s])
    rng = np.random.default_rng(7)
    for state in random_states(rng, 20):
        command = rng.uniform(-1.0, 1.0, 3) * problem.limits
        step = float(rng.uniform(0.005, 0.05))
        ours = np.asarray(interval(state, command, step), float).ravel()
        compiled, _, _, _ = arrival_intervals(problem.pp, tuple(state), 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                              command[None, :], 0, step, p.substeps, problem.m, problem.d,
                                              problem.G, problem.path_limits)  # fmt: skip
        assert np.max(np.abs(ours - np.array(compiled))) <= 1e-10


def test_the_casadi_reference_and_handover_los_are_the_compiled_ones(problem):
    """p_h(t), p_h'(t) against core.reference.reference_sample, and (theta_e, phi_e) against
    reachability.handover_los (the guidance's own functions), at random times and states near p_h: 1e-10."""
    rk = problem.scenario.reference.kernel
    t, s = ca.SX.sym("t"), ca.SX.sym("s", 10)
    p, dp = casadi_reference(ca, rk, t)
    ref = ca.Function("ref", [t], [ca.vertcat(*p, *dp)])
    los = ca.Function("los", [s, t], [ca.vertcat(*casadi_handover_los(ca, s, p, dp, problem.los))])
    rng = np.random.default_rng(8)
    for time, state in zip(rng.uniform(0.0, 40.0, 20), random_states(rng, 20)):
        sample = reference_sample(rk, float(time))
        assert np.max(np.abs(np.asarray(ref(time), float).ravel() - np.array([*sample.p, *sample.dp]))) <= 1e-10
        state[:3] = np.array(sample.p) + rng.normal(0.0, 1.0, 3)  # near the path and away from it (the ramps)
        goal = np.array([*sample.p, *sample.dp, 0.0, 0.0, 0.0, *sample.ddp])
        expected = handover_los(tuple(state), goal, problem.los)
        assert np.max(np.abs(np.asarray(los(state, time), float).ravel() - np.array(expected))) <= 1e-10


def pt_draw_298():
    """The pt-study's draw 298 at T_c = 2 s (auv-track pt-study's draws): the compiled planner has no plan by 2 s,
    its deadline and dive guesses included (draws 0 and 56, the earlier choices here, are now served by them)."""
    from auv_mujoco.studies import montecarlo as mc

    scenario = load_scenario("paper", [("controller.Tc", 2.0), ("simulation.duration", 6.0)])
    return mc.draw_runs(scenario, 299, mc.parse_draws([]), None).member_scenario(scenario, 298)


def test_the_fallback_plans_a_start_the_compiled_planner_misses_and_says_so():
    """pt draw 298 at T_c = 2 s, which the compiled planner has no plan for by 2 s: with planner =
    "compiled+ipopt" the capture's first plan is IPOPT's (its record says so: FallbackPlanner asks IPOPT only
    where the compiled planner found none), arrives by 2 s, keeps |tau| within the actuator limits and passes
    ReachProblem's own check (the compiled flight), recomputed here."""
    from auv_mujoco.engine.capture import CaptureController
    from auv_mujoco.engine.simulation import simulate

    scenario = pt_draw_298().with_overrides([("capture.planner", "compiled+ipopt")])
    capture = CaptureController(make_controller(scenario), scenario, simulate=simulate)
    capture.update_plan(0.0, scenario.initial.eta, scenario.initial.nu)
    record = capture.record()
    assert record["planned_by"] == "ipopt" and record["planned_arrival"] <= 2.0
    _, T, commands = capture.plan
    pr = capture.problem
    assert pr.los == capture.first_los  # the first plan's rows (the re-solves add handover_behind, for their solve)
    assert 0.5 < T <= 2.0 and commands.shape == (pr.params.knots, 3)
    assert np.all(np.abs(commands) <= pr.limits * (1 + 1e-12))
    state = np.array(scenario.initial.eta + scenario.initial.nu, float)
    residuals = pr.all_residuals(np.ravel(commands / pr.limits), pr._arguments(state, T))
    assert pr.error(residuals, state) <= 1.0


def test_a_run_the_compiled_planner_serves_is_bit_for_bit_the_same_with_the_fallback():
    """planner = "compiled+ipopt" calls IPOPT only where the compiled planner has no first plan: a start it
    serves flies the same log (np.array_equal) and the same record, which says who planned (the compiled
    default's does not)."""
    from auv_mujoco.engine.simulation import simulate

    base = [START, ("simulation.duration", 6.0)]
    compiled = simulate(load_scenario("paper", base))
    fallback = simulate(load_scenario("paper", [*base, ("capture.planner", "compiled+ipopt")]))
    assert compiled.extra["capture"]["planned_arrival"] is not None  # the compiled planner served it
    assert "planned_by" not in compiled.extra["capture"]  # the default's record is as it was
    assert np.array_equal(compiled.log, fallback.log)
    record = dict(fallback.extra["capture"])
    assert record.pop("planned_by") == "compiled" and record == compiled.extra["capture"]
