"""Cross-validation: the MuJoCo plant agrees with the analytic plant (issue 4's tolerances).

Two integrations of one physics in different coordinates (joint coordinates
vs body velocities), so their gap is the integration error: <= 1 mm over
20 s at the default step, shrinking at RK4's order.  The 3-D case on
Eq. (5) is where the physics differ (p = -r tan(theta)): that gap must be
large, and vanish with the roll-constrained analytic model.
"""

from __future__ import annotations

import pytest

from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import crossval as cv


@pytest.fixture(scope="module")
def paper():
    return load_scenario("paper")


@pytest.fixture(scope="module")
def open_loop(paper):
    return {case.name: cv.open_loop_case(paper, case) for case in cv.CASES}


@pytest.mark.parametrize("name", ["horizontal", "vertical", "3d-roll-constrained"])
def test_open_loop_agrees_to_integration_accuracy(open_loop, name):
    case = open_loop[name]
    assert case["duration_s"] == 20.0
    assert case["max_position_gap_m"] <= cv.POSITION_TOL  # 1 mm over 20 s (issue 4)
    assert case["max_attitude_gap_rad"] <= cv.ATTITUDE_TOL
    assert case["passed"] is True


def test_planar_cases_stay_planar(open_loop):
    hor, ver = open_loop["horizontal"], open_loop["vertical"]
    assert abs(hor["final_eta_mujoco"][3]) < 1e-12  # theta stays 0
    assert abs(hor["final_eta_mujoco"][4]) > 0.05  # ... while it turns
    assert abs(ver["final_eta_mujoco"][4]) < 1e-12  # psi stays 0
    assert abs(ver["final_eta_mujoco"][3]) > 1e-3  # ... while it pitches


def test_5dof_approximation_gap_is_real_in_3d(open_loop):
    """Eq. (5) drops p = -r tan(theta): over 20 s with |theta| ~ 0.3 the trajectories part by far
    more than integration error (1000x the tolerance), while the roll-constrained model closes it."""
    gap = open_loop["3d-paper-5dof"]["max_position_gap_m"]
    assert gap > 1000 * cv.POSITION_TOL
    assert open_loop["3d-paper-5dof"]["passed"] is None  # reported, not checked
    assert open_loop["3d-roll-constrained"]["max_position_gap_m"] < 1e-6 * gap


@pytest.mark.parametrize("name", ["horizontal", "3d-roll-constrained"])
def test_gap_shrinks_at_rk4_order(paper, name):
    conv = cv.convergence(paper, cv._case(name), dts=(0.04, 0.02, 0.01))
    gaps = [r["max_position_gap_m"] for r in conv["rows"]]
    assert gaps[0] > gaps[1] > gaps[2] > 0
    # 4th order: 16x per halving; >= 2^3.5 = 11x allows for the pre-asymptotic range
    assert conv["min_order"] >= cv.ORDER_MIN and conv["passed"]


def test_closed_loop_on_paper_scenario_agrees(paper):
    """Same controller, trigger, Delta and omega on both plants, the full paper run: the default
    controller completes on MuJoCo, and the summaries agree within 5 % (or 0.005)."""
    out, runs = cv.closed_loop(paper)
    assert runs["mujoco"].completed, runs["mujoco"].failure
    assert runs["mujoco"].samples == paper.simulation.n_steps + 1
    assert out["passed"], out["checks"]
    for check in out["checks"].values():
        a, b = check["ode"], check["mujoco"]
        assert abs(a - b) <= max(0.05 * max(abs(a), abs(b)), 0.005)


def test_crossval_cli_json(tmp_path):
    import json
    import subprocess
    import sys

    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "auv_mujoco.cli",
            "crossval",
            "--json",
            "--no-closed-loop",
            "--set",
            "simulation.dt=0.04",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    names = [c["name"] for c in report["open_loop"]]
    assert names == ["horizontal", "vertical", "3d-paper-5dof", "3d-roll-constrained"]
    for c in report["open_loop"]:
        assert {"max_position_gap_m", "max_attitude_gap_rad", "passed", "tolerance"} <= set(c)
    assert report["passed"] is True


def test_uncertainty_redrawn_every_sample_reaches_both_plants_alike(paper):
    """Section V's second study (Delta ~ U[0, 1] anew each sample): the plants still agree, and
    differ from the nominal run by far more than that (so Delta really reaches MuJoCo)."""
    sc = paper.with_overrides(["uncertainty.mode=random", "uncertainty.delta=1.0"])
    case = cv._case("3d-roll-constrained")
    random = cv.open_loop(sc, case, duration=5.0)
    nominal = cv.open_loop(paper.with_overrides(["uncertainty.mode=none"]), case, duration=5.0)
    assert random["max_position_gap_m"] <= cv.POSITION_TOL
    shift = max(abs(a - b) for a, b in zip(random["final_eta_mujoco"], nominal["final_eta_mujoco"]))
    assert shift > 1e3 * random["max_position_gap_m"]
