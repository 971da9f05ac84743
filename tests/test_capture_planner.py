"""The capture's compiled planner (auv_mujoco/engine/planner.py, issue 28): its plans respect the actuator limits,
the model hull flying them arrives within reach's tolerances (integrated here by scipy's solve_ivp, not the
project's RK4), and the handover residuals are the guidance's own LOS errors (the fallback without a plan:
tests/test_capture.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from auv_mujoco.core.vehicle import paper_model
from auv_mujoco.engine.capture import handover_los_parameters
from auv_mujoco.engine.planner import Planner
from auv_mujoco.engine.reachability import LOS, ReachParams, ReachProblem, handover_los, scaled_errors
from auv_mujoco.engine.simulation import make_controller, simulate
from auv_mujoco.schema.scenario import load_scenario

# a start 2 m off p_h(0) across and below, turned away by 1 rad (tests/test_capture.py's)
START = ("initial.eta", [1.0, 12.0, 11.0, 0.1, 1.0])


@pytest.fixture(scope="module")
def planned():
    scenario = load_scenario("paper", [START, ("uncertainty.delta", 0.15), ("disturbance.scale", 0.0)])
    problem = ReachProblem(scenario, ReachParams())
    problem.free_turns = False
    problem.los = handover_los_parameters(make_controller(scenario), scenario)
    state = np.array(scenario.initial.eta + scenario.initial.nu, float)
    T, commands, err = Planner(problem).earliest(state, 5.0)
    return scenario, problem, state, T, commands, err


def test_the_plan_respects_the_actuator_limits(planned):
    scenario, _, _, T, commands, err = planned
    assert math.isfinite(T) and 0.5 < T <= 5.0 and err <= 1.0
    assert commands.shape == (ReachParams().knots, 3)
    assert np.all(np.abs(commands) <= np.array(scenario.actuators.limits) * (1 + 1e-12))


def test_the_model_hull_flying_the_plan_arrives_within_the_tolerances(planned):
    """Integrated by solve_ivp (RK45, tight tolerances) interval by interval: the arrival within reach's
    per-axis tolerances (0.05 m, 0.05 m/s, 0.05 rad) plus 1 mm / 1 mrad for the integrators' difference."""
    scenario, problem, state, T, commands, _ = planned
    assert_the_model_hull_arrives(problem, state, T, commands)


def assert_the_model_hull_arrives(problem, state, T, commands):
    """The model hull flying ``commands`` from ``state`` (:func:`fly_model_hull`, solve_ivp) arrives at p_h(T)
    within reach's per-axis tolerances (0.05 m, 0.05 m/s, 0.05 rad, 0.05 rad/s for q and r) plus 1 mm / 1 mrad
    for the integrators' difference, its peak pitch within the pitch limit."""
    s, peak_pitch = fly_model_hull(problem, state, T, commands)
    p, v, theta_path, psi_path = problem.target(T)
    rates = paper_model(tuple(s), (0.0, 0.0, 0.0), (0.0,) * 5, (1.0,) * 5, (0.0,) * 5, 0.0)
    slack = 1e-3
    assert np.all(np.abs(s[:3] - p) <= 0.05 + slack)
    assert np.all(np.abs(np.array(rates[:3]) - v) <= 0.05 + slack)
    assert abs(s[3] - theta_path) <= 0.05 + slack
    assert abs((s[4] - psi_path + math.pi) % (2 * math.pi) - math.pi) <= 0.05 + slack
    assert abs(s[8]) <= 0.05 + slack and abs(s[9]) <= 0.05 + slack
    assert peak_pitch <= problem.params.pitch_limit + problem.params.limit_tol


def test_the_handover_residuals_are_the_guidance_own_los_errors():
    """With a constant lookahead (no speed scheduling), the handover's rows are what a fresh paper controller
    computes at that state and time: its logged theta_e, phi_e over the settle band, and its along-track error
    s (delta_u, > 0 ahead of p_h), counted only ahead (of handover_behind behind p_h), over handover_ahead."""
    scenario = load_scenario("paper", [START, ("controller.guidance.lookahead_speed_gain", 0.0)])
    controller = make_controller(scenario)
    los = handover_los_parameters(controller, scenario)
    assert los[0] == 1.0 and los[1] == scenario.controller.params.guidance.lookahead
    problem = ReachProblem(scenario)
    problem.los = los
    rng = np.random.default_rng(5)
    for _ in range(3):
        t = float(rng.uniform(0.0, 10.0))
        ref = scenario.reference.sample(t)
        eta = tuple(np.array(ref.p + (0.0, 0.0)) + rng.uniform(-0.3, 0.3, 5))
        nu = tuple(rng.uniform(-0.2, 0.2, 5) + np.array([0.5, 0, 0, 0, 0]))
        controller.reset()
        out = controller.compute(0.0, eta, nu, ref, (False, False, False))
        theta_e, phi_e = out.diagnostics[list(controller.DIAGNOSTICS).index("los")][1:]
        along = out.diagnostics[list(controller.DIAGNOSTICS).index("delta")][0]
        goal = np.array([*ref.p, *ref.dp, 0.0, 0.0, 0.0, *ref.ddp])
        assert handover_los(np.array(eta + nu), goal, los) == pytest.approx((theta_e, phi_e, along), abs=1e-12)
        residuals = problem.all_residuals(
            np.zeros(3 * problem.params.knots), problem._arguments(np.array(eta + nu), 1.0)
        )
        assert residuals.shape == (19,) and np.all(np.isfinite(residuals[LOS : LOS + 3]))
        assert los[6] == scenario.capture.handover_ahead and los[7] == 0.0  # the capture's re-solves add the margin
        for behind in (0.0, 0.01):  # handover_behind: the row counts from that far behind p_h
            rows = np.empty(19)
            scaled_errors(np.array(eta + nu), np.zeros(3), np.zeros(3), goal, problem.scale, problem.path_limits,
                          problem.params.limit_tol, (*los[:7], behind), rows)  # fmt: skip
            assert rows[LOS + 2] == pytest.approx(max(along + behind, 0.0) / los[6], abs=1e-9)


def fly_model_hull(problem, state, horizon, commands):
    """The model hull's state at ``horizon`` flying the piecewise-constant ``commands`` (N, N m), integrated by
    solve_ivp (RK45, tight tolerances) interval by interval, and the largest |theta| on the way."""
    m, d, G = problem.m, problem.d, problem.G
    s = np.array(state, float)
    edges = np.linspace(0.0, horizon, len(commands) + 1)
    peak_pitch = abs(s[3])
    for (a, b), tau in zip(zip(edges[:-1], edges[1:]), commands):
        sol = solve_ivp(lambda t, y, tau=tuple(tau): paper_model(tuple(y), tau, (0.0,) * 5, m, d, G), (a, b), s,
                        rtol=1e-10, atol=1e-12, max_step=0.01)  # fmt: skip
        s = sol.y[:, -1]
        peak_pitch = max(peak_pitch, np.max(np.abs(sol.y[3])))
    return s, peak_pitch


def test_a_resolve_with_the_behind_margin_hands_over_at_or_behind_p_h(planned):
    """handover_behind = 0.01 m (handover_ahead 0.0125 m times the arrival box 0.8 is 0.01 m): a re-solve of the
    plan's own horizon from its start hands the model hull over at or behind p_h, the along-track error
    (p - p_h) . t computed here from the solve_ivp flight, within 1 mm for the integrators' difference, while
    the other arrival residuals stay within the box."""
    scenario, problem, state, T, commands, _ = planned
    los = problem.los
    try:
        problem.los = (*los[:7], 0.01)
        x, err = Planner(problem).resolve(state, T, (commands / problem.limits).ravel())
    finally:
        problem.los = los
    assert err <= 1.0
    s, _ = fly_model_hull(problem, state, T, x * problem.limits)
    p, v, _, _ = problem.target(T)
    along = float(np.dot(s[:3] - p, v / np.linalg.norm(v)))
    assert along <= 0.0 + 1e-3
    assert np.all(np.abs(s[:3] - p) <= 0.05 + 1e-3)


@pytest.fixture(scope="module")
def envelope_members():
    from auv_mujoco.studies import montecarlo as mc

    scenario = load_scenario(
        "paper", [("capture.mode", "planned"), ("simulation.duration", 6.0), ("uncertainty.mode", "random"),
                  ("uncertainty.delta", 0.3)],
    )  # fmt: skip
    ranges = mc.parse_draws(["position=5.0", "yaw=3.14", "pitch=0.3", "velocity=0.3"])
    return scenario, ranges, mc.draw_runs(scenario, 3, ranges, 2026)


def _without_wall_time(summary):
    return {k: v for k, v in summary.items() if k != "wall_time_s"}


def test_a_batch_with_the_capture_equals_its_members_single_runs(envelope_members):
    """Each member of a captured batch is its single run: the same summary (capture record included) and the
    same decimated log, whether the capture engaged or not."""
    from auv_mujoco.engine.batch import simulate_batch

    scenario, _, runs = envelope_members
    batch = simulate_batch(scenario, runs, log_every=10)
    engaged = 0
    for i in range(runs.n):
        single = simulate(runs.member_scenario(scenario, i))
        assert _without_wall_time(batch.summaries[i]) == _without_wall_time(single.summary())
        rows = single.log[::10]
        np.testing.assert_array_equal(batch.log[: rows.shape[0], :, i], rows)
        engaged += single.extra["capture"]["handover"] is not None
    assert engaged >= 1  # at least one member flew a plan (else this checks only the uncaptured path)


@pytest.mark.parametrize("members", ["mixed", "in time", "engaged"])
def test_a_captured_batch_flies_only_its_members_in_time_as_one_batch(envelope_members, members):
    """The members the controller settles in time are flown as one batch of their own, the engaged ones alone:
    with both kinds, with in-time members only and with engaged members only, every member is its single run
    (summary and decimated log), and the run counts say which path each took."""
    from auv_mujoco.engine.batch import RunSet, simulate_batch

    scenario, _, runs = envelope_members
    nominal = RunSet.nominal(scenario, 2, start=10)  # the paper's start: the controller alone settles in time
    mixed = RunSet(*(np.concatenate([getattr(nominal, f)[:1], getattr(runs, f), getattr(nominal, f)[1:]])
                     for f in ("eta0", "nu0", "seed", "phase", "index")))  # fmt: skip
    chosen = {"mixed": mixed, "in time": nominal, "engaged": runs}[members]
    batch = simulate_batch(scenario, chosen, log_every=25)
    planned = []
    for i in range(chosen.n):
        single = simulate(chosen.member_scenario(scenario, i))
        assert _without_wall_time(batch.summaries[i]) == _without_wall_time(single.summary())
        np.testing.assert_array_equal(batch.log[: single.log[::25].shape[0], :, i], single.log[::25])
        assert batch.done[i] == single.samples and batch.failures[i] == single.failure
        planned.append(single.extra["capture"]["planned_arrival"] is not None)
    expected = {"mixed": [False, True, True, True, False], "in time": [False, False], "engaged": [True] * 3}
    assert planned == expected[members]


def test_the_capture_gives_the_same_result_through_every_executor(envelope_members):
    """montecarlo in this process and on a thread pool (the process pool and dask ship the same plain-data
    chunks to the same montecarlo.run_chunk)."""
    from concurrent.futures import ThreadPoolExecutor

    from auv_mujoco.studies import montecarlo as mc

    scenario, ranges, _ = envelope_members
    serial = mc.run_montecarlo(scenario, 3, ranges, 2026, workers=1, chunk_size=2)
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = mc.run_montecarlo(scenario, 3, ranges, 2026, executor=pool, chunk_size=2)
    assert [_without_wall_time(s) for s in serial.summaries] == [_without_wall_time(s) for s in threaded.summaries]
    assert all("capture" in s for s in serial.summaries)


def test_pt_study_adds_a_tc_row_at_the_estimate_p99_plus_the_margin(tmp_path):
    """--estimate-margin 0.5: a T_c row at the fastest-settling estimate's p99 over the study's own draws + 0.5 s,
    beside the --tc rows, each with its Wilson interval and the estimate's reachable share."""
    import json

    from auv_mujoco.cli.main import main
    from auv_mujoco.studies import montecarlo as mc
    from auv_mujoco.studies.feasibility import settling_estimates

    out = tmp_path / "pt"
    args = ["pt-study", "--runs", "2", "--tc", "[1]", "--estimate-margin", "0.5", "--workers", "1",
            "--set", "simulation.duration=3", "--no-progress", "--json", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    report = json.loads((out / "pt_study.json").read_text())
    scenario = load_scenario("paper", [("simulation.duration", 3.0)])
    draws = mc.draw_runs(scenario, 2, mc.parse_draws([]), None)
    expected = round(
        float(np.percentile(settling_estimates(scenario, draws.eta0, draws.nu0), 99, method="lower")) + 0.5, 3
    )
    rows = report["table"]
    assert [r["Tc"] for r in rows] == sorted([1, expected])
    for r in rows:
        assert r["runs"] == 2 and len(r["settled_within_tc_interval"]) == 2 and "feasible_within_tc" in r


def test_the_capture_flies_on_mujoco_planned_on_its_roll_constrained_hull():
    """--plant mujoco: planned on the analytic roll-constrained model (MuJoCo's hull: ``MujocoPlant.capture_hull``),
    flown on MuJoCo (its compiled stage).  It arrives as the model says: the handover is within the plan's
    0.087 m of p_h (from 2.4 m), at the same sample as the same capture on the analytic roll-constrained plant
    (the compiled loop, a second integrator of the same body), and the flight up to it equals that one to
    1e-5 m (1.2e-6 m measured: the re-solves stop at thresholds, which amplify the plants' 1e-13 m).  After
    the handover the controller's switching terms amplify it further (1.7 mm over 1.4 s, measured), so there
    both are only held within 0.1 m of p_h.  Planned on Eq. (5), as before, MuJoCo handed over 0.15 m off."""
    pytest.importorskip("mujoco")
    flights = {}
    for plant in (("plant.name", "mujoco"), ("plant.model", "roll-constrained")):
        scenario = load_scenario("paper", [START, ("capture.mode", "planned"), ("capture.engage", "always"),
                                           ("simulation.duration", 3.0), plant])  # fmt: skip
        results = simulate(scenario)
        record = results.extra["capture"]
        assert results.completed and record["handover"] is not None and record["reached"] == record["solves"]
        k = int(round(record["handover"] / scenario.simulation.dt))
        distance = np.linalg.norm(results["eta"][:, :3] - results["reference"], axis=1)
        assert distance[0] > 2.0 and distance[k] < 0.087 and np.all(distance[k:] < 0.1)
        flights[results.plant] = results["eta"][:, :3], k
    assert set(flights) == {"MujocoPlant", "AnalyticPlant"}
    (mujoco, k), (analytic, k_analytic) = flights["MujocoPlant"], flights["AnalyticPlant"]
    assert k == k_analytic
    np.testing.assert_allclose(mujoco[: k + 1], analytic[: k + 1], rtol=0, atol=1e-5)


def test_the_deadline_guesses_only_add_plans_the_earlier_stages_missed():
    """surge_switches: where neither the search from max_horizon nor its retry finds a plan by the latest arrival
    (2 s), the search is made at 2 s itself from bang-bang surge guesses. A start the earlier stages serve gets
    the same plan, bit for bit; pt draw 4 (ahead of p_h, which must back off first; draw 3 was such a start
    too, until the finer shortening served it) has no plan without them and one by 2 s with them, within the
    actuator limits and passing ReachProblem's own check."""
    import dataclasses

    from auv_mujoco.engine.capture import capture_planner, capture_problem
    from auv_mujoco.engine.planner import deadline_guesses
    from auv_mujoco.studies import montecarlo as mc

    guesses = deadline_guesses(12, (0.5,))
    assert guesses.shape == (3, 12, 3) and not guesses[0].any()
    assert list(guesses[1, :, 0]) == [-1.0] * 6 + [1.0] * 6 and not guesses[1, :, 1:].any()
    assert np.array_equal(guesses[2], -guesses[1])

    scenario = load_scenario("paper", [("controller.Tc", 2.0)])
    runs = mc.draw_runs(scenario, 5, mc.parse_draws([]), None)  # auv-track pt-study's draws
    p = dataclasses.replace(scenario.capture, dive_guesses=False)  # the surge guesses alone
    problem = capture_problem(scenario, make_controller(scenario), p)
    without, with_guesses = (
        capture_planner(problem, dataclasses.replace(p, surge_switches=())),
        capture_planner(problem, p),
    )
    found = {}
    for k in range(5):
        state = np.concatenate([runs.eta0[k], runs.nu0[k]])
        problem.turn_origin = float(state[4])
        found[k] = (without.earliest(state, 2.0), with_guesses.earliest(state, 2.0), state)
    served = [k for k, ((ta, _, _), _, _) in found.items() if math.isfinite(ta)]
    assert served  # draws 1, 2 and 3 are served by the earlier stages
    for k in served:
        (ta, xa, _), (tb, xb, _), _ = found[k]
        assert tb == ta and np.array_equal(xa, xb), k
    (ta, _, _), (tb, xb, err), state = found[4]
    assert math.isinf(ta) and tb <= 2.0
    assert np.all(np.abs(xb) <= problem.limits * (1 + 1e-12))
    problem.turn_origin = float(state[4])
    assert err <= 1.0 and problem.check(state, tb, xb / problem.limits) <= 1.0


def test_the_dive_guesses_only_add_plans_the_earlier_stages_missed():
    """dive_guesses: where the surge guesses find no plan by the latest arrival (2 s) either, the search is made
    at 2 s from the dive guesses (IPOPT's mean dive plan and its bang-bang form, each mirrored). A start the
    earlier stages serve gets the same plan, bit for bit; pt draw 163 (2.3 m above p_h(0), which must dive) has
    no plan without them and one by 2 s with them, within the actuator limits and passing ReachProblem's own
    check."""
    import dataclasses

    from auv_mujoco.engine.capture import capture_planner, capture_problem
    from auv_mujoco.engine.planner import dive_guesses
    from auv_mujoco.studies import montecarlo as mc

    guesses = dive_guesses(12)
    assert guesses.shape == (4, 12, 3) and not guesses[:, :, 2].any() and np.all(np.abs(guesses) <= 1.0)
    assert np.array_equal(guesses[1], -guesses[0]) and np.array_equal(guesses[3], -guesses[2])
    assert guesses[0, 0, 1] == -1.0 and guesses[0, -1, 1] == -1.0  # nose-down first, level-off at the arrival
    assert dive_guesses(24).shape == (4, 24, 3)  # share-based: any number of knots

    scenario = load_scenario("paper", [("controller.Tc", 2.0)])
    runs = mc.draw_runs(scenario, 164, mc.parse_draws([]), None)  # auv-track pt-study's draws
    p = scenario.capture
    problem = capture_problem(scenario, make_controller(scenario), p)
    without, with_dives = (
        capture_planner(problem, dataclasses.replace(p, dive_guesses=False)),
        capture_planner(problem, p),
    )
    found = {}
    for k in (1, 4, 163):
        state = np.concatenate([runs.eta0[k], runs.nu0[k]])
        problem.turn_origin = float(state[4])
        found[k] = (without.earliest(state, 2.0), with_dives.earliest(state, 2.0), state)
    for k in (1, 4):  # served by the search and by the surge guesses
        (ta, xa, _), (tb, xb, _), _ = found[k]
        assert math.isfinite(ta) and tb == ta and np.array_equal(xa, xb), k
    (ta, _, _), (tb, xb, err), state = found[163]
    assert state[2] < 10.0 - 1.5  # well above p_h(0), at a depth of 10 m
    assert math.isinf(ta) and tb <= 2.0
    assert np.all(np.abs(xb) <= problem.limits * (1 + 1e-12))
    problem.turn_origin = float(state[4])
    assert err <= 1.0 and problem.check(state, tb, xb / problem.limits) <= 1.0


def test_the_retry_only_adds_plans_the_first_search_missed():
    """retry_horizon: a start whose search from max_horizon ends beyond the latest arrival (2 s) is searched once
    more from 1.25 x 2 s. Where the first search found a plan, the retry changes nothing (the same horizon and
    commands, bit for bit); pt draw 29 of seed 0 is found only by the retry, and its plan passes ReachProblem's
    own check."""
    import dataclasses

    from auv_mujoco.engine.capture import capture_planner, capture_problem
    from auv_mujoco.studies import montecarlo as mc

    scenario = load_scenario("paper", [("controller.Tc", 2.0)])
    runs = mc.draw_runs(scenario, 31, mc.parse_draws(["position=2.0", "pitch=0.1", "yaw=0.5"]), 0)
    # the retry alone, without the deadline and dive guesses
    p = dataclasses.replace(scenario.capture, surge_switches=(), dive_guesses=False)
    problem = capture_problem(scenario, make_controller(scenario), p)
    without, with_retry = (
        capture_planner(problem, dataclasses.replace(p, retry_horizon=0.0)),
        capture_planner(problem, p),
    )
    found = {}
    for k in (27, 28, 29, 30):
        state = np.concatenate([runs.eta0[k], runs.nu0[k]])
        problem.turn_origin = float(state[4])
        found[k] = (without.earliest(state, 2.0), with_retry.earliest(state, 2.0), state)
    for k, ((ta, xa, _), (tb, xb, _), _) in found.items():
        if math.isfinite(ta):
            assert tb == ta and np.array_equal(xa, xb), k
    (ta, _, _), (tb, xb, err), state = found[29]
    assert math.isinf(ta) and tb <= 2.0
    problem.turn_origin = float(state[4])
    assert err <= 1.0 and problem.check(state, tb, xb / problem.limits) <= 1.0


def test_the_behind_margin_leaves_the_first_plan_as_it_was():
    """handover_behind acts on the re-solves only: the first plan, whose horizon is the arrival time, is the same
    bit for bit with and without it, and the re-solves' problem counts the along-track row from the margin."""
    from auv_mujoco.engine.capture import CaptureController

    plans = []
    for behind in (0.0, 0.01):
        scenario = load_scenario("paper", [START, ("capture.mode", "planned"), ("capture.engage", "always"),
                                           ("capture.handover_behind", behind)])  # fmt: skip
        capture = CaptureController(make_controller(scenario), scenario, simulate=simulate)
        capture.update_plan(0.0, scenario.initial.eta, scenario.initial.nu)
        assert capture.first_los[7] == 0.0 and capture.resolve_los == (*capture.first_los[:7], behind)
        assert capture.problem.los == capture.first_los  # the re-solves' rows are set only for their solve
        plans.append(capture.plan)
    assert plans[0] is not None and plans[0][:2] == plans[1][:2]
    np.testing.assert_array_equal(plans[0][2], plans[1][2])


def test_the_arrival_grace_serves_only_starts_without_a_plan_by_the_latest_arrival():
    """arrival_grace: pt-study draw 104 (its seed, 0) at T_c = 2 s (2.47 m above p_h(0)) has no first plan by 2 s; with
    the grace it has one by 2 + grace, which the model hull flown by ReachProblem's own check puts on p_h, and
    its re-solves may put T off up to that deadline.  Draw 1, planned by 2 s, has the same first plan bit for bit
    with and without the grace, and its re-solves keep the 2-s deadline."""
    from auv_mujoco.engine.capture import CaptureController
    from auv_mujoco.studies import montecarlo as mc

    base = load_scenario("paper", [("controller.Tc", 2.0), ("capture.engage", "always")])
    runs = mc.draw_runs(base, 105, mc.parse_draws([]), None)
    plans = {}
    for grace in (0.0, 0.05):
        scenario = base.with_overrides([("capture.arrival_grace", grace)])
        for k in (1, 104):
            member = runs.member_scenario(scenario, k)
            capture = CaptureController(make_controller(member), member, simulate=simulate)
            capture.update_plan(0.0, member.initial.eta, member.initial.nu)
            plans[grace, k] = (capture.plan, capture.deadline, capture.first_horizon, capture)
    (plan0, deadline0, _, _), (plan1, deadline1, _, _) = plans[0.0, 1], plans[0.05, 1]
    assert plan0 is not None and plan0[1] <= 2.0 and deadline0 == deadline1 == 2.0
    assert plan0[:2] == plan1[:2]
    np.testing.assert_array_equal(plan0[2], plan1[2])
    assert plans[0.0, 104][0] is None and math.isinf(plans[0.0, 104][2])  # no plan by 2 s without the grace
    plan, deadline, horizon, capture = plans[0.05, 104]
    assert plan is not None and 2.0 < horizon <= 2.05 and deadline == 2.05
    assert capture.record()["planned_arrival"] == horizon
    member = runs.member_scenario(base, 104)
    state = np.array(member.initial.eta + member.initial.nu, float)
    problem = capture.problem
    assert problem.los == capture.first_los
    problem.turn_origin = float(state[4])
    assert np.all(np.abs(plan[2]) <= problem.limits * (1 + 1e-12))
    assert problem.check(state, horizon, plan[2] / problem.limits) <= 1.0


def test_the_measured_first_lookahead_removes_the_handover_sample_spike():
    """guidance.first_lookahead = "measured": the controller's first sample schedules its lookahead on the
    measured surge speed (it has no alpha_c,u yet).  At a start at rest that is the base lookahead, so the
    paper's start runs bit for bit as with "base".  At a capture's handover the controller is reset at speed:
    pt-study draw 389 of seed 1 at T_c = 2 s hands over at 2.05 s, and with "base" the LOS errors at the
    handover sample leave the 0.05-rad band while the samples on either side are well inside it; with
    "measured" that sample is inside the band too."""
    from auv_mujoco.studies import montecarlo as mc

    rest = load_scenario("paper", [("simulation.duration", 2.0)])
    a, b = simulate(rest), simulate(rest.with_overrides([("controller.guidance.first_lookahead", "measured")]))
    for key in a.keys():
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)

    base = load_scenario("paper", [("controller.Tc", 2.0), ("simulation.duration", 3.0)])
    member = mc.draw_runs(base, 390, mc.parse_draws([]), 1).member_scenario(base, 389)
    worst = {}
    for first in ("base", "measured"):
        r = simulate(member.with_overrides([("controller.guidance.first_lookahead", first)]))
        handover = r.extra["capture"]["handover"]
        assert handover is not None and 2.0 < handover <= 2.0 + member.capture.arrival_grace + 1e-9
        k = int(np.argmin(np.abs(r.time - handover)))
        errors = np.abs(r["los"][:, 1:])  # theta_e, phi_e
        worst[first] = (errors[k - 1].max(), errors[k].max(), errors[k + 1].max())
    before, at, after = worst["base"]
    assert before < 0.05 and after < 0.05 and at > 0.05  # the spike: one sample out of the band
    assert max(worst["measured"]) < 0.05


def test_the_second_chain_only_moves_a_first_plan_earlier():
    """second_chain (1.1): where the first shortening, from max_horizon, finds a plan, a second one from zero
    torque on 1.1 times its arrival may end earlier, and the earlier is kept.  Envelope start 8 (seed 2026)
    arrives at 2.89 s after the first chain and about 0.8 s earlier after the second; its plan respects the
    actuator limits and the model hull, flown here by solve_ivp, arrives within reach's per-axis tolerances (1 mm
    and 1 mrad for the integrators' difference).  Start 1, which the second chain does not better, keeps the
    first chain's plan bit for bit."""
    import dataclasses

    from auv_mujoco.engine.capture import capture_planner, capture_problem
    from auv_mujoco.studies import montecarlo as mc
    from auv_mujoco.studies.acceptance import ENVELOPE_DRAWS

    scenario = load_scenario("paper")
    runs = mc.draw_runs(scenario, 9, mc.parse_draws([f"{k}={v!r}" for k, v in ENVELOPE_DRAWS.items()]), 2026)
    p = scenario.capture
    assert p.second_chain == 1.1
    problem = capture_problem(scenario, make_controller(scenario), p)
    one, two = capture_planner(problem, dataclasses.replace(p, second_chain=0.0)), capture_planner(problem, p)
    plans = {}
    for k in (1, 8):
        state = np.concatenate([runs.eta0[k], runs.nu0[k]])
        problem.turn_origin = float(state[4])
        plans[k] = (one.earliest(state, 5.0), two.earliest(state, 5.0), state)
    (t1, x1, _), (t2, x2, _), _ = plans[1]
    assert math.isfinite(t1) and t2 == t1
    np.testing.assert_array_equal(x1, x2)
    (t1, _, _), (t2, x2, err), state = plans[8]
    assert 2.5 < t1 <= 5.0 and t2 < t1 - 0.5 and err <= 1.0
    assert np.all(np.abs(x2) <= problem.limits * (1 + 1e-12))
    assert_the_model_hull_arrives(problem, state, t2, x2)


def test_the_planner_flights_are_in_calm_water_without_the_disturbance_model():
    """A ReachProblem flies calm water with the disturbance model off, not only scaled to zero: the same flight,
    bit for bit, as the scenario's own disturbance model at scale 0 (the paper's omega(t) evaluated at three
    stages of every RK4 step and multiplied by 0)."""
    from auv_mujoco.core.disturbance import NONE, PAPER
    from auv_mujoco.engine.reachability import arrival_state

    scenario = load_scenario("paper", [START])
    problem = ReachProblem(scenario, ReachParams())
    assert scenario.disturbance.model == "paper" and problem.pp.disturbance == NONE and problem.pp.scale == 0.0
    scaled = problem.pp._replace(disturbance=PAPER)
    state = np.array(scenario.initial.eta + scenario.initial.nu, float)
    rng = np.random.default_rng(3)
    for _ in range(5):
        commands = rng.uniform(-1, 1, (problem.params.knots, 3)) * problem.limits
        a = arrival_state(problem.pp, state, commands, 3.0, problem.params.substeps, problem.m, problem.d,
                          problem.G, problem.path_limits)  # fmt: skip
        b = arrival_state(scaled, state, commands, 3.0, problem.params.substeps, problem.m, problem.d,
                          problem.G, problem.path_limits)  # fmt: skip
        assert a == b
