"""The planned capture by default (issue 28): ``paper-v2`` carries it, ``[capture] mode = "auto"`` flies it only
in front of a controller that declares it and on a plant whose hull is the plans' model hull, and the studies
that measure the controller itself read "auto" as "off"."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from auv_mujoco.base import registry
from auv_mujoco.engine.capture import capture_record, latest_arrival, prediction_duration, settling_alone
from auv_mujoco.engine.simulation import capture_mode, simulate
from auv_mujoco.schema.scenario import controller_alone, load_scenario, raw_controller_alone

PLANNED = ("capture.mode", "planned")


def test_paper_names_the_version_that_carries_the_capture():
    assert registry.load("controllers", "paper") is registry.load("controllers", "paper-v2")
    assert registry.load("controllers", "paper-v2").CAPTURE == "planned"
    for name in ("paper-v0", "paper-v1", "fixed-time", "predefined-pi"):
        assert registry.load("controllers", name).CAPTURE == "off", name
    paper = load_scenario("paper")
    assert paper.capture.mode == "auto" and capture_mode(paper) == "planned"


@pytest.mark.parametrize(
    "overrides",
    [
        [("controller.name", "paper-v1")],
        [("controller.name", "fixed-time")],  # the baselines: no plan in front of them unasked
        [("controller.name", "predefined-pi")],
        [("current.speed", 0.2)],  # plans are solved in calm water
        [("plant.name", "mujoco"), ("current.speed", 0.2)],
        [("sensors.eta_noise", [0.01] * 5)],
        [("actuators.dynamics", "lagged"), ("actuators.torque_time_constant", 0.05)],
    ],
)
def test_auto_is_off_where_the_capture_is_not_the_controllers_or_the_hull_not_the_plans(overrides):
    assert capture_mode(load_scenario("paper", overrides)) == "off"
    # an explicit mode is kept, whatever the components say
    assert capture_mode(load_scenario("paper", overrides + [("capture.mode", "off")])) == "off"


def test_auto_plans_on_the_model_that_is_the_plants_hull():
    """The analytic plant names its own model; MuJoCo, whose hull is the roll-constrained body, names that one, and
    the capture's prediction and plans are made on it; a plant that names none (REMUS 100) gets no capture."""
    from auv_mujoco.engine.capture import capture_problem, prediction_overrides
    from auv_mujoco.engine.simulation import capture_hull, make_controller

    for overrides, hull in (([], "paper-5dof"), ([("plant.model", "roll-constrained")], "roll-constrained"),
                            ([("plant.name", "mujoco")], "roll-constrained")):  # fmt: skip
        scenario = load_scenario("paper", overrides)
        assert capture_mode(scenario) == "planned" and capture_hull(scenario) == hull
        model = scenario.with_overrides(prediction_overrides(scenario, hull=hull))
        assert model.plant.name == "ode" and model.vehicle_model == hull
        problem = capture_problem(scenario, make_controller(scenario), hull=hull)
        assert problem.scenario.plant.name == "ode" and problem.scenario.vehicle_model == hull
    assert capture_hull(load_scenario("paper", [("plant.name", "mujoco")])) == "roll-constrained"
    assert capture_mode(load_scenario("remus100-tracking", [("plant.name", "mujoco")])) == "off"


def test_an_explicit_mode_is_kept_and_a_plugin_without_the_attribute_gets_none():
    baseline = load_scenario("paper", [("controller.name", "fixed-time"), PLANNED])
    assert capture_mode(baseline) == "planned"

    class Plugin:  # a plugin controller class that never heard of the capture
        pass

    assert capture_mode(load_scenario("paper"), controller_cls=Plugin) == "off"
    assert capture_mode(load_scenario("remus100-tracking")) == "off"
    assert capture_mode(load_scenario("paper-literal")) == "off"


def test_controller_alone_reads_auto_as_off_and_keeps_planned():
    assert controller_alone(load_scenario("paper")).capture.mode == "off"
    assert controller_alone(load_scenario("paper", [PLANNED])).capture.mode == "planned"
    raw = load_scenario("paper").to_dict()
    assert raw_controller_alone(raw)["capture"]["mode"] == "off"
    raw = load_scenario("paper", [PLANNED]).to_dict()
    assert raw_controller_alone(raw)["capture"]["mode"] == "planned"
    from auv_mujoco.envs.tracking import load_env_scenario

    assert load_env_scenario(None, None).capture.mode == "off"  # the agent is in the controller's place


def test_a_short_run_predicts_as_the_full_run_and_is_its_prefix():
    full = load_scenario("paper", [("simulation.duration", 12.0)])
    short = load_scenario("paper", [("simulation.duration", 2.0)])
    assert prediction_duration(short) == pytest.approx(2.0 * latest_arrival(short)) == pytest.approx(10.0)
    assert prediction_duration(full) == 12.0
    a, b = settling_alone(short, simulate=simulate), settling_alone(full, simulate=simulate)
    assert a == b and a < latest_arrival(full)  # the paper start settles alone (about 3.5 s): no capture
    runs = simulate(short), simulate(full)
    assert runs[0].extra["capture"]["handover"] is None and runs[0].extra["capture"]["controller_alone"] == a
    np.testing.assert_array_equal(runs[0].log, runs[1].log[: len(runs[0].log)])


@pytest.mark.parametrize("tc", [2.0, 5.0])
def test_the_prediction_stopped_off_p_h_after_the_latest_arrival_answers_as_the_full_prediction(tc):
    """settling_alone stops a prediction once it is off p_h after the latest arrival (driver.OffPathAfter): on
    starts it settles in time and starts it does not, its answer is the full prediction's (its distance
    settling by the latest arrival, else late: inf), computed here from the full run with metrics'
    distance settling; a late one is stopped before its end, an in-time one flies to it; and a batch's
    prediction (the N-runs loop, stopped per member at the end of its 256-sample window) decides alike."""
    from auv_mujoco.engine.batch import RunSet, simulate_batch
    from auv_mujoco.engine.capture import prediction_overrides
    from auv_mujoco.engine.metrics import distance_settling

    scenario = load_scenario("paper", [("controller.Tc", tc), ("simulation.duration", 12.0)])
    latest = latest_arrival(scenario)
    starts = [
        scenario.initial.eta,
        (1.5, 9.5, 8.0, 0.0, 0.4),
        (3.0, 11.0, 11.0, 0.05, -0.5),
        (0.0, 10.0, 10.0, 0.0, 0.0),
    ]
    answers, late = [], 0
    for eta in starts:
        s = scenario.with_overrides([("initial.eta", list(eta))])
        model = s.with_overrides(prediction_overrides(s))
        full = simulate(model)
        settled = distance_settling(full)
        expected = settled if full.completed and settled is not None and settled <= latest else math.inf
        answers.append(settling_alone(s, simulate=simulate))
        assert answers[-1] == expected
        stopped = simulate(model, stop_off_path_after=latest)
        if math.isinf(expected):
            late += 1
            assert stopped.failure["channel"] == "engine" and stopped.samples < full.samples
            np.testing.assert_array_equal(stopped.log, full.log[: stopped.samples])  # a prefix of the full run
        else:
            np.testing.assert_array_equal(stopped.log, full.log)
    assert 1 <= late < len(starts)  # both kinds
    runs = RunSet(np.array(starts, float), np.zeros((len(starts), 5)), np.zeros(len(starts), np.int64),
                  np.zeros(len(starts)), np.arange(len(starts)))  # fmt: skip
    model = scenario.with_overrides(prediction_overrides(scenario))
    batch = simulate_batch(model, runs, log_every=None, stop_off_path_after=latest)
    for i, answer in enumerate(answers):
        settled = batch.summaries[i]["distance_to_reference"]["settling_time"]
        assert (batch.failures[i] is None and settled <= latest) == math.isfinite(answer)


def test_a_component_fault_in_the_prediction_is_no_reason_to_plan():
    def faulty(model, controller=None, **_):
        return SimpleNamespace(failure={"time": 0.02, "channel": "trigger", "reason": "raised"}, completed=False)

    alone = settling_alone(load_scenario("paper"), simulate=faulty)
    assert alone == -math.inf and alone <= latest_arrival(load_scenario("paper"))  # the run without the capture
    assert capture_record("late", alone)["controller_alone"] is None


def test_a_late_start_is_captured_and_lands_sooner_than_paper_v1_alone():
    from auv_mujoco.studies import montecarlo as mc
    from auv_mujoco.studies.acceptance import ENVELOPE_DRAWS, ENVELOPE_OVERRIDES

    scenario = load_scenario("paper", list(ENVELOPE_OVERRIDES) + [("simulation.duration", 12.0)])
    runs = mc.draw_runs(scenario, 12, mc.parse_draws([f"{k}={v!r}" for k, v in ENVELOPE_DRAWS.items()]), 2026)
    members = (runs.member_scenario(scenario, i) for i in range(runs.n))
    # the first envelope start the controller alone reaches late (about half of them are)
    member = next(m for m in members if settling_alone(m, simulate=simulate) > latest_arrival(m))
    v2 = simulate(member)
    v1 = simulate(member.with_overrides([("controller.name", "paper-v1")]))
    record = v2.extra["capture"]
    assert record["handover"] is not None and record["flight_samples"] > 0
    assert "capture" not in v1.extra
    s2 = v2.summary()["distance_to_reference"]["settling_time"]
    s1 = v1.summary()["distance_to_reference"]["settling_time"]
    # on p_h by the latest arrival, give or take the handover's settling (the envelope's criterion is 2 T_c)
    assert s2 is not None and s2 <= latest_arrival(member) + 1.0 and (s1 is None or s2 < s1)


def test_the_run_summary_says_what_the_capture_did():
    from auv_mujoco.cli.commands.run import capture_line

    flown = capture_record("late", 6.2, planned_arrival=2.5, handover=2.6, solves=[(0, 2.5, 0.5)], flight_samples=9)
    assert capture_line(flown, 5.0).startswith("planned capture: flown until the handover at 2.600 s")
    assert "not needed" in capture_line(capture_record("late", 3.5), 5.0)
    assert "no plan by the latest arrival" in capture_line(capture_record("late", 6.2), 5.0)
    assert "no plan by the latest arrival" in capture_line(capture_record("late", None), 5.0)


def test_a_controller_check_that_fails_beside_the_plan_hands_over_there_on_both_loops():
    """The earlier default of issue 10 (no margin guard) behind the capture: its bound check, computed beside
    the plan, fails at 0.421 s on the paper's start. The controller then takes over at that sample, reset (as
    at the pitch abort), instead of the run stopping; the compiled and the Python loop agree bit for bit."""
    from auv_mujoco.studies.acceptance import EARLIER_DEFAULT

    scenario = load_scenario("paper", list(EARLIER_DEFAULT) + [("simulation.duration", 1.0)])
    compiled, python = simulate(scenario), simulate(scenario, engine="python")
    assert compiled.extra["engine"] == "compiled" and compiled.completed and python.completed
    record = compiled.extra["capture"]
    assert record["handover"] is not None and record["handover"] < record["planned_arrival"]
    assert record["flight_samples"] == round(record["handover"] / scenario.simulation.dt)
    assert python.extra["capture"] == record
    np.testing.assert_array_equal(compiled.log, python.log)
    # alone, the same controller completes too (no plan, no beside-the-plan check)
    assert simulate(controller_alone(scenario)).completed
