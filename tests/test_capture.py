"""The planned capture (auv_mujoco/engine/capture.py): the plan is what the actuators get, it arrives, and the
handover gives the controller a fresh start.

Every check is against a computation of its own: the distance to p_h from the
log and the reference, a fresh paper controller at the handover state, the
compiled default run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mujoco.cli.main import main
from auv_mujoco.engine.capture import CaptureController, CaptureParams
from auv_mujoco.engine.simulation import make_controller, python_only_stage, simulate
from auv_mujoco.schema.scenario import load_scenario

PLANNED = ("capture.mode", "planned")
# a start 2 m off p_h(0) across and below, turned away by 1 rad
START = ("initial.eta", [1.0, 12.0, 11.0, 0.1, 1.0])


def distance(results) -> np.ndarray:
    return np.linalg.norm(results["eta"][:, :3] - results["reference"], axis=1)


@pytest.fixture(scope="module")
def calm():
    """On the model hull (Delta = model_delta, constant) in calm water, the capture's own case."""
    scenario = load_scenario(
        "paper",
        [PLANNED, START, ("simulation.duration", 8.0), ("uncertainty.delta", CaptureParams().model_delta),
         ("disturbance.scale", 0.0)],
    )  # fmt: skip
    from auv_mujoco.engine.simulation import loop_components, make_plant, simulate_python

    controller, trigger = loop_components(scenario)  # the capture's wrappers, as simulate builds them
    assert isinstance(controller, CaptureController)
    results = simulate_python(scenario, make_plant(scenario), controller, trigger)
    return scenario, controller, results


def test_off_is_the_compiled_loop_and_planned_the_python_one():
    from auv_mujoco.engine.simulation import compiled_loop, loop_components, plant_class

    for overrides, wrapped in (([("capture.mode", "off")], False), ([PLANNED], True)):
        scenario = load_scenario("paper", overrides)
        assert python_only_stage(scenario) is None
        controller, trigger = loop_components(scenario)
        assert isinstance(controller, CaptureController) is wrapped
        # the wrapper has no kernel: the compiled loop is refused on the components' own answer
        assert (compiled_loop(scenario, plant_class(scenario), controller, trigger) is None) is wrapped
    assert simulate(load_scenario("paper", [("simulation.duration", 0.01)])).extra["engine"] == "compiled"


def test_the_actuators_get_the_plan_and_it_arrives_on_p_h(calm):
    scenario, controller, results = calm
    assert results.completed
    T = controller.end
    assert 0.5 < T <= controller.p.max_horizon and controller.handover == pytest.approx(T, abs=1.5e-3)
    k = int(round(controller.handover / scenario.simulation.dt))
    applied = results["applied"]
    assert np.all(np.abs(applied) <= np.array(scenario.actuators.limits) + 1e-9)
    # before the handover the held torque is piecewise constant: it changes only at a re-solve or a knot
    changes = np.flatnonzero(np.any(np.diff(applied[:k], axis=0) != 0.0, axis=1)) + 1
    solves = len(controller.solves)
    assert 0 < len(changes) <= solves * (controller.knots + 1)
    # and each change was transmitted, on the channels that changed
    fired = results["triggered"][:k].astype(bool)
    np.testing.assert_array_equal(fired[1:], np.diff(applied[:k], axis=0) != 0.0)
    # on the model hull the flight ends on p_h: within the search's per-axis tolerance (0.087 m in all)
    d = distance(results)
    assert d[k] <= math.sqrt(3) * 0.05
    # and the controller keeps it there
    assert np.max(d[k:]) < 0.1
    # the plan ends on the tangent's yaw nearest the start's (no loop): within pi of psi(0), plus the tolerance
    assert abs(results["eta"][k, 4] - results["eta"][0, 4]) <= math.pi + 0.05
    record = controller.record()
    assert controller.alone > controller.deadline  # why it planned: the controller alone is late
    assert record["handover"] == controller.handover and record["planned_arrival"] == controller.solves[0][1]


def test_at_the_handover_the_controller_starts_afresh(calm):
    """The bound logged at the handover is what a new controller computes at t = 0 from that state."""
    scenario, controller, results = calm
    k = int(round(controller.handover / scenario.simulation.dt))
    fresh = make_controller(scenario)
    fresh.reset()
    out = fresh.compute(
        0.0, tuple(results["eta"][k]), tuple(results["nu"][k]), scenario.reference.sample(k * scenario.simulation.dt),
        (False, False, False),
    )  # fmt: skip
    names = list(fresh.DIAGNOSTICS)
    np.testing.assert_array_equal(results["bound"][k], out.diagnostics[names.index("bound")])
    # the scenario's trigger restarts there: every channel transmits, what a new trigger sends at k = 0
    from auv_mujoco.engine.simulation import make_trigger

    held, fired, _ = make_trigger(scenario).update(0, 0.0, out)
    assert all(fired) and results["triggered"][k].all()
    np.testing.assert_array_equal(results["held"][k], held)


def test_after_the_handover_the_compiled_loop_continues_the_python_one_bit_for_bit(calm):
    """simulate flies the capture on the compiled loop, re-solves between chunks, and runs the rest on the
    compiled loop (the controller and trigger on a clock started at the handover): the same log as the Python
    loop all the way."""
    scenario, controller, results = calm
    hybrid = simulate(scenario)
    assert hybrid.extra["engine"] == "compiled"
    assert hybrid.extra["capture"]["handover"] == controller.handover
    assert hybrid.extra["capture"]["flight_samples"] == int(round(controller.handover / scenario.simulation.dt))
    np.testing.assert_array_equal(hybrid.log, results.log)


@pytest.mark.parametrize("abort_pitch", [1.45, 0.2])
@pytest.mark.parametrize("plant", ["ode", "mujoco"])
def test_the_compiled_flight_is_the_python_loop_bit_for_bit_under_random_delta(abort_pitch, plant):
    """The envelope's conditions (Delta redrawn in U[0, 0.3] at every sample, the disturbance on): the compiled
    flight draws Delta in sample order across its chunks and re-solves at the Python loop's samples; with a
    low abort_pitch the handover comes from the pitch, mid-chunk.  Every logged number equals the Python
    loop's, and so does the capture's record, on the analytic plant and on MuJoCo (its flight
    ``kernel.mujoco_flight_chunk``, the run after the handover on MuJoCo's compiled stage from the mjData the
    flight left)."""
    overrides = [PLANNED, START, ("capture.engage", "always"), ("capture.abort_pitch", abort_pitch),
                 ("simulation.duration", 6.0), ("uncertainty.mode", "random"), ("uncertainty.delta", 0.3),
                 ("simulation.seed", 7), ("plant.name", plant)]  # fmt: skip
    scenario = load_scenario("paper", overrides)
    compiled = simulate(scenario)
    python = simulate(scenario, engine="python")
    assert compiled.extra["engine"] == "compiled" and python.extra["engine"] == "python"
    assert compiled.plant == python.plant == ("MujocoPlant" if plant == "mujoco" else "AnalyticPlant")
    record = compiled.extra["capture"]
    assert record["handover"] is not None and record["solves"] >= 2  # flown in more than one chunk
    assert record == python.extra["capture"]
    np.testing.assert_array_equal(compiled.log, python.log)


def test_on_mujoco_the_flight_starts_from_mujocos_own_reading_of_the_start():
    """An envelope start with a drawn velocity, whose (qpos, qvel) read back differ from the scenario's numbers in
    the last bit: the compiled flight plans from MuJoCo's own reading, as the Python loop does, so the two runs
    are equal bit for bit.  (Planned from the scenario's numbers, 22 of 100 envelope starts settled otherwise
    than on the Python loop: the planner's thresholds amplify the last bit.)"""
    from auv_mujoco.engine.simulation import make_plant
    from auv_mujoco.studies import acceptance as acc
    from auv_mujoco.studies import montecarlo as mc

    overrides = [*acc.ENVELOPE_OVERRIDES, ("simulation.duration", 4.0), ("plant.name", "mujoco")]
    scenario = load_scenario("paper", overrides)
    runs = mc.draw_runs(scenario, 6, mc.parse_draws([f"{k}={v!r}" for k, v in acc.ENVELOPE_DRAWS.items()]), 2026)
    member = runs.member_scenario(scenario, 5)
    read = make_plant(member).reset(member.initial.eta, member.initial.nu, 0.0)
    assert tuple(read.nu) != tuple(member.initial.nu)  # the case this test is about
    compiled, python = simulate(member), simulate(member, engine="python")
    assert compiled.extra["engine"] == "compiled" and compiled.extra["capture"]["handover"] is not None
    assert compiled.extra["capture"] == python.extra["capture"]
    np.testing.assert_array_equal(compiled.log, python.log)


def test_without_a_plan_it_is_the_default_run_bit_for_bit():
    """A start whose earliest horizon exceeds max_horizon is left to the controller from t = 0: the same
    numbers as the compiled loop's."""
    overrides = [START, ("simulation.duration", 1.0)]
    scenario = load_scenario("paper", overrides + [PLANNED, ("capture.max_horizon", 0.1)])
    planned = simulate(scenario)
    assert planned.extra["engine"] == "compiled"  # the fallback: the mode = "off" run, reported as such
    assert planned.extra["capture"]["planned_arrival"] is None and planned.extra["capture"]["handover"] is None
    assert planned.extra["capture"]["flight_samples"] == 0  # nothing flown on the plan
    assert planned.summary()["capture"] == planned.extra["capture"]  # and the run's summary says so
    default = simulate(load_scenario("paper", overrides + [("capture.mode", "off")]))
    assert default.extra["engine"] == "compiled"
    np.testing.assert_array_equal(planned.log, default.log)


def test_late_engage_leaves_a_start_the_controller_settles_in_time_to_it():
    """The paper's start: the controller alone is on p_h by 3.5 s < T_c, so engage = "late" (the default)
    runs the compiled loop without a capture, bit for bit the default run; "always" plans it."""
    overrides = [("simulation.duration", 8.0)]
    default = simulate(load_scenario("paper", overrides))
    late = simulate(load_scenario("paper", overrides + [PLANNED]))
    assert late.extra["engine"] == "compiled" and late.extra["capture"]["handover"] is None
    np.testing.assert_array_equal(late.log, default.log)
    assert late.scenario["capture"]["mode"] == "planned"  # the run's scenario as given, not the one flown
    # the prediction: the default controller on the model hull (Delta = model_delta, calm water), its distance
    # settling computed here from the log
    model_scenario = load_scenario(
        "paper",
        overrides
        + [
            ("uncertainty.mode", "constant"),
            ("disturbance.scale", 0.0),
            ("uncertainty.delta", CaptureParams().model_delta),
        ],
    )
    model = simulate(model_scenario)
    outside = np.flatnonzero(distance(model) > 0.1)  # metrics.distance_band
    predicted = (outside[-1] + 1) * model_scenario.simulation.dt
    assert late.extra["capture"]["controller_alone"] == pytest.approx(predicted, abs=1.5e-3)
    assert predicted < 5.0
    always = simulate(load_scenario("paper", overrides + [PLANNED, ("capture.engage", "always")]))
    assert always.extra["capture"]["flight_samples"] > 0 and always.extra["capture"]["handover"] is not None


def test_an_envelope_start_with_delta_and_the_disturbance_settles_before_t_c():
    """The first start of the acceptance tier (Delta ~ U[0, 0.3] at every sample, the disturbance): the
    default settles at 5.2 s; the capture re-solves its way onto p_h before T_c = 5 s."""
    from auv_mujoco.studies import acceptance as acc
    from auv_mujoco.studies import montecarlo as mc

    scenario = load_scenario("paper", list(acc.ENVELOPE_OVERRIDES) + [("simulation.duration", 8.0), PLANNED])
    ranges = mc.parse_draws([f"{k}={v!r}" for k, v in acc.ENVELOPE_DRAWS.items()])
    member = mc.draw_runs(scenario, 1, ranges, 2026).member_scenario(scenario, 0)
    results = simulate(member)
    assert results.completed
    d = distance(results)
    outside = np.flatnonzero(d > member.metrics.distance_band)
    settled = (outside[-1] + 1) * member.simulation.dt if outside.size else 0.0
    assert settled < member.controller.params.Tc
    assert results.summary()["distance_to_reference"]["settling_time"] == pytest.approx(settled, abs=1.5e-3)


@pytest.mark.parametrize(
    "override, field",
    [
        ('capture.mode="maybe"', "capture.mode"),
        ("capture.replan_every=0", "capture.replan_every"),
        ("capture.model_delta=1", "capture.model_delta"),
        ("capture.max_evaluations=5", "capture.max_evaluations"),
        ('capture.engage="sometimes"', "capture.engage"),
        ('capture.planner="scipy"', "capture.planner"),
    ],
)
def test_bad_capture_values_exit_2_naming_the_field(tmp_path, capsys, override, field):
    out = tmp_path / "out"
    assert main(["run", "--set", override, "--out", str(out)]) == 2
    assert field in capsys.readouterr().err
    assert not out.exists()


def test_the_ipopt_planner_without_casadi_exits_2_naming_the_field(tmp_path, capsys, monkeypatch):
    """capture.planner = "compiled+ipopt" where casadi cannot be found (hidden here, whether installed or not):
    exit 2 naming the field, the value and what is allowed, before anything is simulated or written."""
    import importlib.util

    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "casadi" else find_spec(name, *a))
    out = tmp_path / "out"
    assert main(["run", "--set", 'capture.planner="compiled+ipopt"', "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "capture.planner" in err and "compiled+ipopt" in err and "'compiled'" in err and "casadi" in err
    assert not out.exists()


def test_the_ipopt_planner_on_mujoco_exits_2_naming_the_field(tmp_path, capsys):
    """MuJoCo's capture plans on the roll-constrained hull, which the IPOPT planner does not write (it solves
    Eq. (5)): exit 2 naming capture.planner, before anything is simulated or written."""
    pytest.importorskip("casadi")
    out = tmp_path / "out"
    args = ["run", "--plant", "mujoco", "--set", 'capture.planner="compiled+ipopt"', "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "capture.planner" in err and "'compiled'" in err and "roll-constrained" in err
    assert not out.exists()


def test_the_capture_is_refused_for_remus(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "--scenario", "remus100", "--set", 'capture.mode="planned"', "--out", str(out)]) == 2
    assert "capture.mode" in capsys.readouterr().err
    assert not out.exists()


def test_the_gymnasium_environments_refuse_the_capture():
    from auv_mujoco.base.errors import ScenarioError
    from auv_mujoco.envs.tracking import load_env_scenario

    with pytest.raises(ScenarioError, match="capture.mode"):
        load_env_scenario(None, {"capture.mode": "planned"})


def planned_with_resolves_reaching_from(overrides):
    """(scenario, its capture after the first plan, the horizons its re-solves try, [h]): the planner's re-solve
    replaced by one that reaches p_h (error 0.5) exactly on horizons >= h (set h through the list), else misses
    (2.0), so that the horizons the capture tries are its own arithmetic."""
    scenario = load_scenario("paper", [PLANNED, START, ("capture.engage", "always"), *overrides])
    capture = CaptureController(make_controller(scenario), scenario, simulate=simulate)
    capture.update_plan(0.0, scenario.initial.eta, scenario.initial.nu)
    tried: list[float] = []
    reach = [math.inf]

    def resolve(state0, horizon, x0, start=0.0, budget=None):
        tried.append(horizon)
        return np.asarray(x0, float).reshape(-1, 3), 0.5 if horizon >= reach[0] else 2.0

    capture.planner.resolve = resolve
    return scenario, capture, tried, reach


def test_a_resolve_that_misses_puts_t_off_by_the_small_slips_first():
    """[capture] slip (0.01, 0.03, 0.1, 0.3): a re-solve that does not reach p_h by T tries T itself, then the time
    left times 1.01, 1.03, 1.1 and 1.3 (each within the deadline), in that order, and flies the first that reaches;
    where none reaches, the plan is flown on.  The planner's re-solve is replaced here by one that misses
    below a chosen horizon, so that the horizons tried are the capture's own arithmetic, checked against
    left * (1 + share).  T itself is tried twice, with the handover's margin behind p_h and without it.  The
    slip's own share is flown here (slip_resolution 100: no bisection, tested below)."""
    scenario, capture, tried, reach = planned_with_resolves_reaching_from([("capture.slip_resolution", 100.0)])
    assert scenario.capture.slip == (0.01, 0.03, 0.1, 0.3)
    t = capture.next_solve
    left = capture.end - t
    # T itself twice: with the handover's margin behind p_h, then without it (CaptureController.resolve_rows)
    for reach[0], shares in ((left * 1.03, (0.0, 0.0, 0.01, 0.03)), (math.inf, (0.0, 0.0, 0.01, 0.03, 0.1, 0.3))):
        tried.clear()
        end = capture.end
        capture.next_solve = t
        capture.update_plan(t, scenario.initial.eta, scenario.initial.nu)
        assert len(tried) == len(shares)
        for h, share in zip(tried, shares):
            assert h == pytest.approx(min(left * (1.0 + share), capture.deadline - t), rel=1e-12)
        if math.isfinite(reach[0]):
            assert capture.end == pytest.approx(t + left * 1.03, rel=1e-12)  # flown: arrives 3 % of the time left later
            capture.end = end
        else:
            assert capture.end == end  # none reached: the plan is flown on


@pytest.mark.parametrize("share", [0.005, 0.02, 0.07, 0.2, 0.29])
def test_a_slip_that_reaches_is_shortened_to_the_earliest_horizon_a_resolve_reaches(share):
    """[capture] slip_resolution (0.02 s): where a slip reaches p_h after a smaller one (or T itself) missed, T is
    put off by the shortest horizon between the two that a re-solve reaches, within slip_resolution of it.  The
    planner's re-solve is replaced by one that reaches exactly from left * (1 + share) on, so the earliest horizon
    is known in closed form; every horizon tried after the reaching slip lies between the longest miss and it,
    each try halving the interval (bisection)."""
    scenario, capture, tried, reaching = planned_with_resolves_reaching_from([])
    resolution = scenario.capture.slip_resolution
    assert resolution == 0.02
    t = capture.next_solve
    left = capture.end - t
    reach = reaching[0] = left * (1.0 + share)
    capture.update_plan(t, scenario.initial.eta, scenario.initial.nu)
    flown = capture.end - t
    assert reach <= flown <= reach + resolution + 1e-12
    shares = [0.0, *scenario.capture.slip]
    slip = next(s for s in shares[1:] if left * (1.0 + s) >= reach)  # the first slip that reaches
    missed = left * (1.0 + shares[shares.index(slip) - 1])
    first = tried.index(min(h for h in tried if h == pytest.approx(left * (1.0 + slip), rel=1e-12)))
    low, high = missed, left * (1.0 + slip)
    for h in tried[first + 1 :]:
        assert h == pytest.approx(0.5 * (low + high), rel=1e-12)  # each try halves the interval left
        low, high = (low, h) if h >= reach else (h, high)
    assert high - low <= resolution
    assert flown == pytest.approx(high, rel=1e-12)
