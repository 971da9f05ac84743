"""Every scenario of models/*.toml x plant x command through the CLI: a run, a Monte-Carlo study (2 runs),
a sweep (2 values) and a pt-study (2 draws), 1 s each.  Each exits with its documented code and writes its
outputs, and none raises (``cli.main`` in this process: an exception would be a traceback at the shell).
The batch path is exercised (2 runs in one chunk), which sent REMUS 100 to the paper vehicle's kernel
(``KeyError: 'remus100'``)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from auv_mujoco.cli import main as cli
from auv_mujoco.schema.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted(p.stem for p in (ROOT / "models").glob("*.toml"))
PLANT_CLASSES = {"ode": ("AnalyticPlant", "RemusAnalyticPlant"), "mujoco": ("MujocoPlant", "RemusMujocoPlant")}
DURATION = 1.0
STOPS = {"paper-literal": 3}
"""Single runs that legitimately stop: the literal reading fails at 3 ms, exit 3 (docs/diagnosis.md)."""

OUTPUTS = {
    "run": ("results.npz", "scenario.toml", "summary.json"),
    "montecarlo": ("runs.csv", "summary.json", "summary.md"),
    "sweep": ("runs.csv", "summary.json", "summary.md"),
    "pt-study": ("runs.csv", "pt_study.json", "pt_study.md"),
}
FIGURES = {
    "montecarlo": ("settling_time.png", "success_geometry.png"),
    "pt-study": ("pt_study.png", "settling_time.png", "success_geometry.png"),
}
ARGS = {
    "run": [],
    "montecarlo": ["--runs", "2", "--workers", "1"],
    "sweep": ["--grid", "controller.Tc=[2, 5]", "--workers", "1"],
    "pt-study": ["--runs", "2", "--tc", "[1]", "--workers", "1"],
}
ROWS = {"montecarlo": 2, "sweep": 2, "pt-study": 2}


def test_the_matrix_covers_every_scenario():
    assert {"paper", "paper-literal", "paper-random", "remus100", "remus100-tracking"} <= set(SCENARIOS)


@pytest.mark.parametrize("command", list(OUTPUTS))
@pytest.mark.parametrize("plant", list(PLANT_CLASSES))
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_every_scenario_runs_on_every_plant_in_every_command(scenario, plant, command, tmp_path, capsys):
    out = tmp_path / "out"
    args = [command, "--scenario", scenario, "--set", f"simulation.duration={DURATION}", "--no-progress"]
    args += ["--set", f'plant.name="{plant}"', "--out", str(out)] + ARGS[command]
    figures = FIGURES.get(command, ()) if plant == "ode" else ()
    if command in FIGURES and not figures:
        args.append("--no-figures")  # the figures read the runs' table, not the plant: drawn once per scenario
    rc = cli.main(args)
    captured = capsys.readouterr()
    assert "Traceback" not in captured.out + captured.err
    expected = STOPS.get(scenario, 0) if command == "run" else 0
    assert rc == expected, captured.err
    for name in OUTPUTS[command] + figures:
        assert (out / name).stat().st_size > 0, name
    n = load_scenario(scenario, [("simulation.duration", DURATION)]).simulation.n_steps
    if command == "run":
        summary = json.loads((out / "summary.json").read_text())
        assert summary["plant"] in PLANT_CLASSES[plant]
        assert summary["completed"] == (rc == 0)
        if rc == 0:
            assert summary["samples"] == n + 1
        else:
            assert summary["failure"]["channel"] and summary["samples"] < n + 1
        return
    with (out / "runs.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == ROWS[command]
    for row in rows:  # a completed run logged every sample; a failed one says where
        if row["completed"] == "true":
            assert int(row["samples"]) == n + 1
        else:
            assert row["failure.channel"] and int(row["samples"]) < n + 1
    record = json.loads((out / ("pt_study.json" if command == "pt-study" else "summary.json")).read_text())
    study = record["study"]
    assert f'plant.name="{plant}"' in study["overrides"]
    if command == "montecarlo":
        assert record["runs"] == 2 and record["completed"] == sum(r["completed"] == "true" for r in rows)
    elif command == "sweep":
        assert [p["values"]["controller.Tc"] for p in record["points"]] == [2, 5]
        assert sorted(float(r["Tc"]) for r in rows) == [2.0, 5.0]
    else:
        assert [(t["Tc"], t["runs"]) for t in record["table"]] == [(1, 2)]
