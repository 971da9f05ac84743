"""The repaired default tracks: acceptance criteria of the repair issue as tests.

Each criterion is recomputed here from the raw logged arrays (positions,
velocities, errors, bounds, trigger flags), not read from the summary, so a
bug in ``metrics.py`` cannot make these pass.  Thresholds are the
acceptance criteria (docs/diagnosis.md), not fitted to today's numbers;
today's margins are 5-10x (e.g. max error after T_c ~0.01 against 0.1).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies.acceptance import varied_cases


def check_tracks(r, paper_scenario: bool):
    assert r.failure is None, r.failure
    t = r.time
    Tc = r.Tc
    after = t >= Tc
    delta, bound = r["delta"], r["bound"]
    # the prescribed performance constraint |delta| < varpi held at every sample
    assert np.all(np.abs(delta) < bound)
    # after T_c: |rho_e - rho_d| <= 0.1 m, |theta_e|, |phi_e| <= 0.1 rad
    assert np.max(np.abs(delta[after]), axis=0) == pytest.approx([0, 0, 0], abs=0.1)
    # no reversing: u < 0 on at most 1 % of the samples after T_c
    assert np.mean(r["nu"][after, 0] < 0) <= 0.01
    # no spinning where the path turns less than half a turn
    ref = r["reference"]
    path_heading = np.unwrap(np.arctan2(np.gradient(ref[:, 1]), np.gradient(ref[:, 0])))
    if abs(path_heading[-1] - path_heading[0]) < np.pi:
        assert abs(r["eta"][-1, 4] - r["eta"][0, 4]) < 2 * np.pi
    # the trigger saves >= 90 % of the transmissions in every channel
    assert np.all(1.0 - r["triggered"].mean(axis=0) >= 0.9)
    if paper_scenario:
        distance = np.linalg.norm(r["eta"][:, :3] - ref, axis=1)
        assert distance.mean() <= 0.3


def test_paper_scenario_tracks():
    check_tracks(simulate(load_scenario("paper")), paper_scenario=True)


def test_random_uncertainty_tracks():
    r = simulate(load_scenario("paper-random", [("simulation.seed", 1)]))
    # the random-Delta scenario really redraws Delta in [0, 1]
    d = r["uncertainty"]
    assert d.min() >= 0.0 and d.max() <= 1.0 and np.std(d[:, 0]) > 0.2
    check_tracks(r, paper_scenario=True)


@pytest.mark.parametrize("index", [0, 6, 12], ids=["paper-path", "helix", "line"])
def test_varied_start_tracks(index):
    case = varied_cases()[index]
    scenario = load_scenario(case.scenario, list(case.overrides) + [("simulation.duration", 20.0)])
    check_tracks(simulate(scenario), paper_scenario=False)


def test_literal_reading_fails_cleanly(tmp_path):
    out = tmp_path / "literal"
    proc = subprocess.run(
        [sys.executable, "-m", "auv_mujoco.cli", "run", "--scenario", "paper-literal", "--json", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["completed"] is False
    failure = summary["failure"]
    assert failure["channel"] in ("u", "q", "r") and failure["reason"]
    assert 0.0 < failure["time"] < 40.0
    # the results up to the failure are saved
    assert (out / "results.npz").exists() and (out / "scenario.toml").exists()
    with np.load(out / "results.npz") as data:
        assert data["time"].shape[0] == summary["samples"] >= 1
        assert all(np.all(np.isfinite(data[k])) for k in data.files if k != "_meta")


def _row(completed=True, settle=1.0, violations=0, reverse=0.0, turns=0.0, ref_turns=0.0):
    return {
        "completed": completed,
        "distance_to_reference.settling_time": settle,
        "bound_violations": violations,
        "reverse_fraction_after_tc": reverse,
        "net_yaw_turns": turns,
        "reference_turns": ref_turns,
    }


def test_envelope_judge_applies_the_issue_targets():
    from auv_mujoco.studies.acceptance import judge_envelope

    good = [_row(settle=s) for s in np.linspace(0.0, 9.9, 100)]  # all within 2 T_c = 10 s, median 4.95
    checks = judge_envelope(good, Tc=5.0)
    assert all(ok for ok, _, _ in checks.values())
    # one run in a hundred still outside at 2 T_c: 99 % -> met; two: 98 % -> missed
    one = good[:99] + [_row(settle=None)]
    two = good[:98] + [_row(settle=12.0), _row(settle=None)]
    name = "|p - p_h| <= 0.1 m for all t >= 2 T_c"
    assert judge_envelope(one, 5.0)[name][0] and not judge_envelope(two, 5.0)[name][0]
    assert not judge_envelope(good[:-1] + [_row(completed=False, settle=None)], 5.0)["no run stops"][0]
    assert not judge_envelope([_row(settle=6.0)] * 3, 5.0)["median distance settling time <= T_c"][0]
    assert not judge_envelope(good + [_row(reverse=0.02)], 5.0)["reversing after T_c <= 1 % in every run"][0]
    assert not judge_envelope(good + [_row(turns=1.6, ref_turns=0.3)], 5.0)["net yaw turns within +-1 of the path's"][0]
    assert not judge_envelope(good + [_row(violations=1)], 5.0)["no bound violation"][0]


def test_envelope_tier_small_n_never_stops():
    # the Monte-Carlo tier at small N (the 1000-run figures come from `auv-track acceptance`);
    # short runs: the never-stop property concerns every sample, not the settling
    from auv_mujoco.studies.acceptance import ENVELOPE_DRAWS, judge_envelope, run_envelope

    scenario, table = run_envelope(8, seed=11, duration=3.0, workers=1)
    assert len(table) == 8
    # the draws span the stated envelope about the paper's start
    eta0 = np.array([[r[f"eta0.{k}"] for k in ("x", "y", "z", "theta", "psi")] for r in table])
    start = np.array(load_scenario("paper").initial.eta)
    assert np.all(np.abs(eta0[:, :3] - start[:3]) <= ENVELOPE_DRAWS["position"])
    assert np.all(np.abs(eta0[:, 4] - start[4]) <= np.pi)
    assert scenario.uncertainty.mode == "random" and scenario.uncertainty.delta == 0.3
    checks = judge_envelope(table, scenario.controller.params.Tc)
    assert checks["no run stops"][0], [r["failure.reason"] for r in table if not r["completed"]]
    assert checks["no bound violation"][0]


def test_acceptance_json_writes_null_for_a_median_that_never_settles(run_cli):
    # 0.5 s envelope runs: no start comes within 0.1 m of p_h (the capture's plans arrive after about 0.9 s at
    # the median even at the actuator limits: docs/reach.md), so the tier's median settling time (and the
    # upper end of its interval) is infinite; JSON has no inf, and allow_nan=False used to raise here
    proc = run_cli(
        "acceptance", "--per-reference", "1", "--mc-runs", "3", "--mc-duration", "0.5", "--json", timeout=300
    )
    assert proc.returncode == 3, proc.stderr  # a criterion fails: exit 3, not a traceback
    assert "Traceback" not in proc.stderr
    median = json.loads(proc.stdout)["envelope"]["checks"]["median distance settling time <= T_c"]
    assert median["passed"] is False and median["value"] is None and median["interval"] == [None, None]


def test_a_set_on_a_pinned_key_moves_the_default_and_not_the_earlier_default():
    """`acceptance --set controller.ell=1.5` changes the default's paper run but not the earlier default's,
    which pins ell = 1 (before the fix the pins came first and the user's value replaced them); a key the
    earlier default does not pin (the actuator limits) reaches both."""
    from auv_mujoco.studies.acceptance import EARLIER_DEFAULT, paper_baseline_check

    assert dict(EARLIER_DEFAULT)["controller.ell"] == 1.0
    _, new, old = paper_baseline_check([("controller.ell", 1.5)])
    _, base_new, base_old = paper_baseline_check()
    assert old["mean_abs_error"] == base_old["mean_abs_error"]  # the same run, to the bit
    assert new["mean_abs_error"] != base_new["mean_abs_error"]
    limits = [("actuators.limits", [150.0, 240.0, 240.0])]
    _, _, old_limited = paper_baseline_check(limits)
    expected = simulate(load_scenario("paper", limits + list(EARLIER_DEFAULT) + [("capture.mode", "off")])).summary()
    assert old_limited["mean_abs_error"] == expected["mean_abs_error"]
    assert old_limited["mean_abs_error"] != base_old["mean_abs_error"]
