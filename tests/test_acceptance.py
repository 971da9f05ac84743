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

from auv_mujoco.acceptance import varied_cases
from auv_mujoco.scenario import load_scenario
from auv_mujoco.simulation import simulate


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
    proc = subprocess.run([sys.executable, "-m", "auv_mujoco.cli", "run", "--scenario", "paper-literal",
                           "--json", "--out", str(out)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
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
