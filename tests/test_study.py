"""The comparison study: its definition reads the scenarios, its tables match its JSON,
failures are reported (not crashed on), and the fixed bound fails where the
self-adjusting one does not."""

from __future__ import annotations

import csv
import json
import math
import re

import numpy as np
import pytest

from auv_mujoco.base.params import flat_table
from auv_mujoco.cli import main as cli
from auv_mujoco.engine.results import Results
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import controller_alone, load_scenario
from auv_mujoco.studies import study

BY_NAME = {r.name: r for r in study.RUNS}


def cli_set(pairs):
    args = []
    for key, value in pairs:
        text = json.dumps(value) if not isinstance(value, str) else value
        args += ["--set", f"{key}={text}"]
    return args


@pytest.fixture(scope="module")
def short_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    code = cli.main(
        ["reproduce", "--out", str(out), "--no-progress", "--no-figures"] + cli_set([("simulation.duration", 0.4)])
    )
    return code, out, json.loads((out / "study.json").read_text())


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def number(text):
    return None if text == "" else float(text)


# --------------------------------------------------------------------------- definition
def test_study_reads_the_scenarios_as_they_are():
    # the proposed run is the embedded default, untouched
    # the paper's study runs the controller alone (controller_alone: no capture in front of it)
    assert study.run_scenario(BY_NAME["proposed"]).to_dict() == controller_alone(load_scenario("paper")).to_dict()
    # the baselines keep the whole controller table; only the name (and its own gains) differ
    paper = load_scenario("paper").to_dict()["controller"]
    r1 = study.run_scenario(BY_NAME["reference-1"]).to_dict()["controller"]
    assert r1["name"] == "fixed-time"
    assert {k: v for k, v in r1.items() if k in paper and k != "name"} == {
        k: v for k, v in paper.items() if k != "name"
    }
    # baseline thresholds come from the scenario's paper trigger (j, jbar, eps, mu0)
    trig = load_scenario("paper").trigger.params
    fixed = study.run_scenario(BY_NAME["fixed-threshold"]).trigger.params
    assert (fixed.m, fixed.m_bar, fixed.epsilon) == (trig.j, trig.j_bar, trig.epsilon)
    rel = study.run_scenario(BY_NAME["relative-threshold"]).trigger.params
    assert (rel.mu, rel.j) == (trig.mu0, trig.j)
    # each fixed bound is its self-adjusting run with kappa_c1 = 0 and nothing else changed
    for adjusting, fixed_bound in (("random", "random-fixed-bound"), ("random-reading", "random-reading-fixed-bound")):
        rnd = study.run_scenario(BY_NAME[adjusting]).to_dict()
        fb = study.run_scenario(BY_NAME[fixed_bound]).to_dict()
        assert fb["controller"].pop("kappa_c1") == [0.0, 0.0, 0.0]
        assert rnd["controller"].pop("kappa_c1") != [0.0, 0.0, 0.0]
        assert fb == rnd
    # the reading pair: paper-random's uncertainty, paper-literal's controller, three readings
    reading = study.run_scenario(BY_NAME["random-reading"]).to_dict()
    literal = flat_table(load_scenario("paper-literal").to_dict()["controller"])
    assert reading["uncertainty"] == load_scenario("paper-random").to_dict()["uncertainty"]
    changed = {k for k in literal if flat_table(reading["controller"])[k] != literal[k]}
    assert changed <= {"bound.transform", "bound.bound_rate", "bound.release"}


def test_matched_trigger_table_follows_the_scenario():
    table = {
        "name": "paper",
        "mu0": [0.1, 0.2, 0.3],
        "j": [1.0, 2.0, 3.0],
        "j_bar": [9.0, 9.0, 9.0],
        "epsilon": [0.5, 0.5, 0.5],
        "d_mu": [1.0, 1.0, 1.0],
    }
    assert study.matched_trigger_table("dynamic-threshold", table) == {
        "name": "dynamic-threshold",
        "m": [1.0, 2.0, 3.0],
        "m_bar": [9.0, 9.0, 9.0],
        "epsilon": [0.5, 0.5, 0.5],
    }
    # another scenario trigger: the baseline keeps its own documented defaults
    assert study.matched_trigger_table("fixed-threshold", {"name": "periodic", "every": 2}) == {
        "name": "fixed-threshold"
    }


# --------------------------------------------------------------------------- one command
def test_reproduce_writes_every_run_and_exits_0(short_study):
    code, out, doc = short_study
    assert code == 0
    assert list(doc["runs"]) == [r.name for r in study.RUNS]
    for name, rec in doc["runs"].items():
        assert rec["summary"] is not None, rec.get("error")
        r = Results.load(rec["results_dir"])
        # each saved folder is the run: its sample count and failure are the summary's
        assert r.samples == rec["summary"]["samples"]
        assert r.failure == rec["summary"]["failure"]


def test_tables_match_the_json(short_study):
    _, out, doc = short_study
    runs = doc["runs"]

    def ours(name, *path):
        s = runs[name]["summary"]
        if s["failure"] is not None:
            return None
        for p in path:
            s = s[p]
        return s

    # Table 4: CSV ours = JSON (repr round-trips floats exactly); paper = the paper's
    rows = {r["Method"]: r for r in read_csv(out / "table4.csv")}
    for name in ("reference-1", "reference-2", "proposed"):
        row = rows[runs[name]["label"]]
        for i, (e, sym) in enumerate(zip(study.ERRORS, ("ρ_e (m)", "θ_e (rad)", "φ_e (rad)"))):
            assert number(row[f"mean {sym} ours"]) == ours(name, "mean_abs_error", e)
            assert number(row[f"mean {sym} paper"]) == study.PAPER["table4"][name][i]
    # Table 5: triggers recounted from the saved trigger flags, saved = 1 - triggers / samples
    rec = runs["proposed"]
    saved = Results.load(rec["results_dir"])
    for i, row in enumerate(read_csv(out / "table5.csv")):
        if ours("proposed", "samples") is None:
            assert row["triggers ours"] == ""
            continue
        n_trig = int(np.sum(saved["triggered"][:, i] > 0.5))
        assert int(row["triggers ours"]) == n_trig
        assert number(row["saved ours"]) == pytest.approx(1 - n_trig / saved.samples, rel=1e-12)
        assert int(row["samples ours"]) == saved.samples
    # Table 6: every trigger's saved share is its run's
    for i, row in enumerate(read_csv(out / "table6.csv")):
        ch = "uqr"[i]
        for name, label in study.TABLE6_RUNS + study.TABLE6_EXTRA:
            value = ours(name, "saved", ch)
            assert (number(row[f"{label} ours"]) if value is not None else row[f"{label} ours"]) == (
                value if value is not None else study.failure_text(runs[name])
            )
    # the untriggered run transmits at every sample
    assert ours("untriggered", "saved", "u") in (None, 0.0)
    # every table's CSV holds the JSON's rows, cell for cell
    for key, table in doc["tables"].items():
        with open(out / f"{key}.csv", newline="") as f:
            header, *cells = list(csv.reader(f))
        assert header == table["columns"]
        assert len(cells) == len(table["rows"]) > 0
        for csv_row, json_row in zip(cells, table["rows"]):
            for text, value in zip(csv_row, json_row):
                if value is None:
                    assert text == ""
                elif isinstance(value, (int, float)) and not isinstance(value, bool):
                    assert float(text) == value
                else:
                    assert text == str(value)


def markdown_table(text, title_start):
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("### " + title_start))

    def cells(line):  # split on unescaped |
        return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip()[1:-1])]

    header = cells(lines[i + 2])
    rows = []
    for line in lines[i + 4 :]:
        if not line.startswith("|"):
            break
        row = cells(line)
        assert len(row) == len(header), line
        rows.append(dict(zip(header, row)))
    return rows


def test_markdown_matches_the_json(short_study):
    _, out, doc = short_study
    md = (out / "tables.md").read_text()
    rows = {r["Method"]: r for r in markdown_table(md, "Table 4")}
    for name in ("reference-1", "reference-2", "proposed"):
        s = doc["runs"][name]["summary"]
        row = rows[doc["runs"][name]["label"]]
        for e, sym in zip(study.ERRORS, ("ρ_e (m)", "θ_e (rad)", "φ_e (rad)")):
            cell = row[f"mean {sym} ours"]
            if s["failure"] is None:
                # printed with 6 decimals: within half a unit of the last digit
                assert float(cell) == pytest.approx(s["mean_abs_error"][e], abs=5e-7)
            else:
                assert cell == "–" and row["Status"] == study.failure_text(doc["runs"][name])
    # every table renders with one cell per column (a stray | would break this)
    for key, table in doc["tables"].items():
        assert len(markdown_table(md, table["title"])) == len(table["rows"])
    for i, row in enumerate(markdown_table(md, "Table 6")):
        for name, label in study.TABLE6_RUNS:
            value = doc["runs"][name]["summary"]["saved"]["uqr"[i]]
            if doc["runs"][name]["summary"]["failure"] is None:
                # printed as a percentage with 2 decimals
                assert float(row[f"{label} ours"].rstrip("%")) / 100 == pytest.approx(value, abs=5e-5)
            assert float(row[f"{label} paper"].rstrip("%")) / 100 == pytest.approx(
                study.PAPER["table6"][name][i], abs=5e-5
            )


# --------------------------------------------------------------------------- failures
def test_a_failed_run_is_reported_in_place_of_numbers(short_study):
    _, _, doc = short_study
    records = json.loads(json.dumps(doc["runs"]))
    records["reference-2"]["summary"]["failure"] = {"time": 1.234, "channel": "q", "reason": "transform (24) singular"}
    records["fixed-threshold"]["summary"] = None
    records["fixed-threshold"]["error"] = "ScenarioError: bad"
    t4, _, t6 = study.build_tables(records)[:3]
    row = next(r for r in t4.rows if r[0] == records["reference-2"]["label"])
    # status names time and channel; the numbers are blanks, never the partial run's
    assert row[1] == "failed at t = 1.234 s (q)"
    assert row[2:8:2] == [None, None, None] and row[8] is None
    assert any("1.234 s, channel q: transform (24) singular" in n for n in t4.notes)
    assert "–" in t4.markdown().split(records["reference-2"]["label"])[1].splitlines()[0]
    # a run that could not even start is reported too
    assert all(r[1] == "error (not run)" for r in t6.rows)
    assert any("ScenarioError: bad" in n for n in t6.notes)


def test_fixed_bound_fails_cleanly_where_the_self_adjusting_bound_does_not(tmp_path):
    """Fig. 10 against Fig. 9 on the random-Delta scenario, through the study's own
    pair with the paper's controller (NOTES 8-10 readings), which saturates."""
    fixed = simulate(study.run_scenario(BY_NAME["random-reading-fixed-bound"], None, [("simulation.duration", 3.0)]))
    assert fixed.failure is not None, "the fixed bound should meet the error (Fig. 10)"
    t_f, ch = fixed.failure["time"], fixed.failure["channel"]
    assert fixed.failure["reason"].startswith("transform (24) singular")
    i = "uqr".index(ch)
    # clean: the samples before the failure are kept, and at the last one the error
    # was within 1 % of the bound (one 1 ms step before it reached it)
    assert fixed.samples == round(t_f / 0.001)
    ratio = abs(fixed["delta"][-1, i]) / fixed["bound"][-1, i]
    assert 0.99 < ratio < 1.0
    folder = fixed.save(tmp_path / "fixed")
    assert Results.load(folder).failure == fixed.failure
    # the self-adjusting bound passes the same instant (same seed, same Delta draws)
    duration = math.ceil((t_f + 0.05) * 1000) / 1000
    adjusting = simulate(study.run_scenario(BY_NAME["random-reading"], None, [("simulation.duration", duration)]))
    assert adjusting.completed, adjusting.failure
    np.testing.assert_array_equal(adjusting["uncertainty"][:50], fixed["uncertainty"][:50])
    # because it widened: somewhere before t_f the bound was above the un-widened one
    assert adjusting["widening"][: fixed.samples].max() > 0.0
    # and the study's table reports exactly this failure
    records = {
        "random-reading": {"label": "r", "summary": adjusting.summary()},
        "random-reading-fixed-bound": {"label": "f", "summary": fixed.summary()},
    }
    rows = study.table_bounds(records).rows
    assert rows[0][2] == "completed, no singularity"
    assert rows[1][2:5] == ["failed", t_f, ch]


@pytest.mark.parametrize(
    "argv,field",
    [
        (["--only", "nonsense"], "--only"),
        (["--set", "controller.nonsense=1"], "controller.nonsense"),
        (["--workers", "0"], "--workers"),
    ],
)
def test_bad_input_exits_2_before_running(tmp_path, capsys, argv, field):
    code = cli.main(["reproduce", "--out", str(tmp_path / "s"), "--no-progress"] + argv)
    assert code == 2
    assert field in capsys.readouterr().err
    assert not (tmp_path / "s").exists()  # nothing simulated, nothing written


def test_figures_hook_gets_every_saved_run(short_study, tmp_path, monkeypatch):
    import sys
    import types

    _, _, doc = short_study
    seen = {}
    fake = types.ModuleType("auv_mujoco.base.figures")
    fake.write_study_figures = lambda runs, out_dir: seen.update(runs=runs, out_dir=out_dir)
    monkeypatch.setitem(sys.modules, "auv_mujoco.base.figures", fake)
    status = study.write_figures(tmp_path, doc["runs"])
    assert status.startswith("written")
    # one loaded Results per run, keyed by the study's run names, as saved
    assert list(seen["runs"]) == list(doc["runs"])
    assert all(seen["runs"][n].samples == doc["runs"][n]["summary"]["samples"] for n in doc["runs"])
    # a failing figure writer is reported, not raised: the tables are already safe
    fake.write_study_figures = lambda runs, out_dir: 1 / 0
    assert study.write_figures(tmp_path, doc["runs"]).startswith("failed: ZeroDivisionError")
