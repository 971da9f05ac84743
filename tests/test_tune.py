"""``auv-track tune`` (docs/tune.md): the optimiser, its storage, its inputs and its tuned scenario.

Budgets are small: a synthetic objective through the same plumbing (space, objective, storage, sampler,
executor) for the known optimum; the CLI on 2-s runs of a few starts for the rest.
"""

from __future__ import annotations

import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.cli.main import main as cli_main
from auv_mujoco.schema.scenario import build_scenario, controller_alone, load_scenario
from auv_mujoco.studies import montecarlo as mc
from auv_mujoco.studies import tune

pytest.importorskip("optuna")

# ---------------------------------------------------------------- a known optimum
TC_BEST, ELL_BEST = 3.3, 1.2


def synthetic_chunk(task):
    """A stand-in for run_chunk: every start's 'distance' is a bowl with its minimum at Tc = 3.3,
    ell = 1.2 (the scale of ell is log), shifted per start by its initial x so that the starts matter
    but not the minimiser."""
    c = task["scenario"]["controller"]
    bowl = (c["Tc"] - TC_BEST) ** 2 + (math.log(c["ell"] / ELL_BEST)) ** 2
    summaries = []
    for x in task["runs"]["eta0"][:, 0]:
        summaries.append(
            {
                "completed": True,
                "distance_to_reference": {"mean": bowl + 0.01 * float(x) ** 2},
                "itae": {"rho": 1.0, "theta": 0.0, "phi": 0.0},
                "control_energy": {"u": 1.0 / c["ell"], "q": 0.0, "r": 0.0},
                "saturated_fraction": {"u": 0.0, "q": 0.0, "r": 0.0},
                "saved": {"u": 0.9, "q": 0.9, "r": 0.9},
            }
        )
    return {"summaries": summaries}


def _config(scenario, space, objective=None, n_starts=3, seed=0, **kw):
    return tune.TuneConfig(
        scenario=scenario.to_dict(),
        dims=tune.parse_space(space, scenario),
        objective=tune.parse_objective(objective),
        ranges=mc.DrawRanges(),
        n_starts=n_starts,
        seed=seed,
        source=scenario.source,
        **kw,
    )


@pytest.mark.parametrize("sampler", ["cmaes", "tpe"])
def test_tuner_finds_a_known_optimum(tmp_path, sampler):
    """The bowl's minimiser within 0.25 in Tc (4 % of its 2-8 range) and 10 % in ell (of 0.5-5) after 64
    trials (optuna 3.6's TPE, the floor, came within 0.19; a random search of 64 trials lands a trial in
    that box about one time in three)."""
    scenario = load_scenario("paper")
    space = {"controller.Tc": {"low": 2.0, "high": 8.0}, "controller.ell": {"low": 0.5, "high": 5.0, "scale": "log"}}
    config = _config(scenario, space, sampler=sampler)
    result = tune.run_tune(config, 64, f"sqlite:///{tmp_path / 'study.db'}", work=synthetic_chunk)
    best = result.study.best_trial.params
    assert abs(best["controller.Tc"] - TC_BEST) < 0.25
    assert abs(math.log(best["controller.ell"] / ELL_BEST)) < 0.1
    assert len(tune.complete_trials(result.study)) == 64


def test_no_worse_picks_the_best_trial_no_worse_than_the_given_scenario(tmp_path):
    """energy = 1 / ell in the synthetic runs: no worse than the paper's ell = 2 means ell >= 2, which
    excludes the bowl's minimum (1.2); the tuned trial is the least value among the trials with ell >= 2."""
    scenario = load_scenario("paper")
    space = {"controller.Tc": {"low": 2.0, "high": 8.0}, "controller.ell": {"low": 0.5, "high": 5.0, "scale": "log"}}
    config = _config(scenario, space, {"weights": {"distance": 1.0}, "no_worse": ["energy"]})
    result = tune.run_tune(config, 16, f"sqlite:///{tmp_path / 'study.db'}", work=synthetic_chunk)
    rep = tune.report(result, 0, work=synthetic_chunk)
    assert rep["given_on_tuning_starts"] == {"energy": pytest.approx(0.5, rel=1e-12)}
    within = [t for t in tune.complete_trials(result.study) if t.params["controller.ell"] >= 2.0]
    assert within and rep["best"]["number"] == min(within, key=lambda t: t.values[0]).number
    assert result.study.best_trial.params["controller.ell"] < 2.0  # the constraint mattered
    assert "controller.ell = " in tune.tuned_toml(result, rep, None)


def test_constraints_bound_the_tuned_trial_by_the_scenario_as_given(tmp_path):
    """constraints = ["energy"]: energy = 1 / ell, so no worse than the paper's ell = 2 (0.5, computed
    here) means ell >= 2; the bound is the scenario as given on the tuning starts, the tuned trial the
    least value among the trials that meet it, and the report says how many do; CMA-ES takes no
    constraints (bad input)."""
    scenario = load_scenario("paper")
    space = {"controller.Tc": {"low": 2.0, "high": 8.0}, "controller.ell": {"low": 0.5, "high": 5.0, "scale": "log"}}
    objective = {"weights": {"distance": 1.0}, "constraints": ["energy"]}
    config = tune.set_bounds(_config(scenario, space, objective), work=synthetic_chunk)
    assert config.bounds == (("energy", pytest.approx(0.5, rel=1e-12)),)
    result = tune.run_tune(config, 16, f"sqlite:///{tmp_path / 'study.db'}", work=synthetic_chunk)
    rep = tune.report(result, 0, work=synthetic_chunk)
    within = [t for t in tune.complete_trials(result.study) if t.params["controller.ell"] >= 2.0]
    assert within and rep["best"]["number"] == min(within, key=lambda t: t.values[0]).number
    assert rep["constraints"] == {"bounds": {"energy": 0.5}, "feasible_trials": len(within), "tuned_feasible": True}
    least = min(tune.complete_trials(result.study), key=lambda t: t.values[0])
    assert least.params["controller.ell"] < 2.0  # the constraint mattered
    unbounded = tune.run_tune(
        _config(scenario, space, objective), 2, f"sqlite:///{tmp_path / 'b.db'}", work=synthetic_chunk
    )
    assert unbounded.config.bounds == config.bounds  # a tune given none bounds them by the scenario as given
    with pytest.raises(ScenarioError, match="--sampler = 'cmaes'"):
        _config(scenario, space, objective, sampler="cmaes")


def test_objective_aggregates_by_hand():
    """mean, CVaR and worst of the weighted per-start cost, computed here from the summaries."""
    summaries = synthetic_chunk(
        {"scenario": {"controller": {"Tc": 4.0, "ell": 1.0}}, "runs": {"eta0": np.arange(10.0)[:, None] * np.ones(5)}}
    )["summaries"]
    summaries[3] = dict(summaries[3], completed=False)
    cost = np.array([s["distance_to_reference"]["mean"] + 0.5 * 1.0 for s in summaries])
    cost[3] = 7.0 * (1 + 0.5)  # a stopped run: the penalty in every metric
    for aggregate, expect in (("mean", cost.mean()), ("worst", cost.max()), ("cvar", np.sort(cost)[-3:].mean())):
        obj = tune.parse_objective(
            {
                "weights": {"distance": 1.0, "itae.rho": 0.5},
                "aggregate": aggregate,
                "cvar_level": 0.3,
                "failure_penalty": 7.0,
            }
        )
        (value,), attrs = obj.values(summaries)
        assert value == pytest.approx(expect, rel=1e-12)
        assert attrs["stops"] == 1


# ---------------------------------------------------------------- bad input
SPACE_OK = '"controller.Tc" = {low = 2.0, high = 6.0}\n'


@pytest.mark.parametrize(
    "space, objective, key",
    [
        ('"controller.lambdaX" = {low = 1, high = 2}', "", "space.controller.lambdaX"),
        ('"controller.lambda2[3]" = {low = 0.1, high = 2}', "", "space.controller.lambda2[3]"),
        ('"controller.Tc[0]" = {low = 1, high = 2}', "", "space.controller.Tc[0]"),
        ('"controller.Tc" = {low = 3, high = 2}', "", "space.controller.Tc.high"),
        ('"controller.Tc" = {low = 0, high = 2, scale = "log"}', "", "space.controller.Tc.low"),
        ('"controller.Tc" = {low = 1, high = 2, scale = "cubic"}', "", "space.controller.Tc.scale"),
        ('"controller.Tc" = {low = 1, high = 2, step = 1}', "", "space.controller.Tc.step"),
        ('"controller.Tc" = {low = -1, high = 2}', "", "space.controller.Tc.low"),  # the scenario refuses T_c <= 0
        ('"controller.lambda1[0]" = {low = 0.5, high = 1.5}', "", "space.controller.lambda1[0].high"),  # < 1
        ('"controller.name" = {low = 1, high = 2}', "", "space.controller.name"),  # not a number
        ('"simulation.dt" = {low = 0.001, high = 0.01}', "", "space.simulation.dt"),
        (SPACE_OK, "weights = {distanse = 1.0}", "objective.weights.distanse"),
        (SPACE_OK, "weights = {itae.psi = 1.0}", "objective.weights.itae.psi"),
        (SPACE_OK, "weights = {distance = -1.0}", "objective.weights.distance"),
        (SPACE_OK, "weights = {distance = 0.0}", "objective.weights"),
        (SPACE_OK, 'aggregate = "median"', "objective.aggregate"),
        (SPACE_OK, "cvar_level = 1.5", "objective.cvar_level"),
        (SPACE_OK, 'mode = "pareto"', "objective.weights"),
        (SPACE_OK, 'mode = "lexicographic"', "objective.mode"),
        (SPACE_OK, "budget = 3", "objective.budget"),
        (SPACE_OK, 'no_worse = ["transmision"]', "objective.no_worse"),
        (SPACE_OK, 'constraints = ["itae.psi"]', "objective.constraints"),
        (SPACE_OK, 'constraints = "itae"', "objective.constraints"),
    ],
)
def test_bad_space_or_objective_is_exit_2_naming_the_key(tmp_path, capsys, space, objective, key):
    spec = tmp_path / "spec.toml"
    spec.write_text(f"[space]\n{space}\n\n[objective]\n{objective}\n")
    out = tmp_path / "out"
    code = cli_main(
        ["tune", "--space", str(spec), "--objective", str(spec), "--trials", "2", "--out", str(out), "--no-progress"]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert f"bad input: {key} = " in err
    assert not out.exists()  # nothing written


def test_dotted_metric_names_in_toml():
    """TOML reads ``itae.rho = 1`` as a nested table; the objective reads it back as the metric itae.rho."""
    assert tune.parse_objective({"weights": {"itae": {"rho": 1.0}, "distance": 2.0}}).weights == (
        ("itae.rho", 1.0),
        ("distance", 2.0),
    )
    with pytest.raises(ScenarioError, match="objective.weights.itae.psi"):
        tune.parse_objective({"weights": {"itae": {"psi": 1.0}}})


ELL_STILL, ELL_CURRENT = 1.2, 2.4


def current_bowl_chunk(task):
    """Every start's 'distance' is a bowl in log(ell) whose minimum moves with the case's current: 1.2 in
    still water, 2.4 at 0.3 m/s; a tune over the two cases must find the minimiser of their mean, the
    geometric mean sqrt(1.2 * 2.4) (the two bowls have the same curvature in log(ell))."""
    c = task["scenario"]["controller"]
    best = ELL_CURRENT if task["scenario"]["current"]["speed"] > 0 else ELL_STILL
    bowl = math.log(c["ell"] / best) ** 2
    out = synthetic_chunk({"scenario": {"controller": {"Tc": TC_BEST, "ell": c["ell"]}}, "runs": task["runs"]})
    for x, summary in zip(task["runs"]["eta0"][:, 0], out["summaries"]):
        summary["distance_to_reference"]["mean"] = bowl + 0.01 * float(x) ** 2
    return out


def test_an_objective_over_cases_tunes_their_mean(tmp_path):
    """cases = [{}, {current.speed = 0.3}]: every trial runs every start in both (2 x 3 summaries), and
    the best ell is within 10 % of the analytic minimiser of the mean, away from either case's own."""
    scenario = load_scenario("paper")
    space = {"controller.ell": {"low": 0.5, "high": 5.0, "scale": "log"}}
    objective = {"weights": {"distance": 1.0}, "cases": [{}, {"current": {"speed": 0.3}}]}
    config = _config(scenario, space, objective)
    assert config.objective.cases == ((), (("current.speed", 0.3),))
    seen = []

    def counted(task):  # in-process (no executor): the work function is called per case
        seen.append(task["scenario"]["current"]["speed"])
        return current_bowl_chunk(task)

    result = tune.run_tune(config, 24, f"sqlite:///{tmp_path / 'study.db'}", work=counted)
    assert seen[:2] == [0.0, 0.3] and len(seen) == 2 * 24
    best = result.study.best_trial
    ell = best.params["controller.ell"]
    assert abs(math.log(ell / math.sqrt(ELL_STILL * ELL_CURRENT))) < 0.1
    # the value is the mean of the two cases' bowls, recomputed here
    x2 = 0.01 * np.mean(mc.draw_runs(scenario, 3, mc.DrawRanges(), 0).eta0[:, 0] ** 2)
    expected = 0.5 * (math.log(ell / ELL_STILL) ** 2 + math.log(ell / ELL_CURRENT) ** 2) + x2
    assert best.values[0] == pytest.approx(expected, rel=1e-9)
    rep = tune.report(result, 0, work=current_bowl_chunk)
    assert "- cases: every start once in each of as given; current.speed = 0.3" in tune.markdown(rep)
    assert "each in 2 cases (as given; current.speed = 0.3)." in tune.tuned_toml(result, rep, None)


def test_a_bad_case_is_exit_2_naming_the_case_and_key():
    scenario = load_scenario("paper")
    for case, key in (({"current.sped": 0.3}, "objective.cases[1].current.sped"), ([1], "objective.cases")):
        with pytest.raises(ScenarioError) as err:
            cases = [{}, case] if isinstance(case, dict) else case
            _config(scenario, {"controller.ell": {"low": 0.5, "high": 5.0}}, {"cases": cases})
        assert err.value.field == key


# ---------------------------------------------------------------- storage: kill, resume, executors
TUNE = ("tune", "--trials", "16", "--batch", "4", "--starts", "3", "--duration", "1", "--holdout", "0", "--no-progress")
SPACE = """[space]
"controller.ell" = {low = 0.5, high = 4.0}
"controller.lambda_z2" = {low = 0.3, high = 3.0, scale = "log"}

[objective]
weights = {distance = 1.0, itae = 0.01}
"""


def _trials(db):
    with sqlite3.connect(db) as con:
        rows = con.execute("SELECT trial_id, number, state FROM trials ORDER BY number").fetchall()
        params = con.execute("SELECT trial_id, param_name, param_value FROM trial_params").fetchall()
        values = con.execute("SELECT trial_id, value FROM trial_values").fetchall()
    by_id = {tid: {"number": n, "state": st, "params": {}, "value": None} for tid, n, st in rows}
    for tid, name, v in params:
        by_id[tid]["params"][name] = v
    for tid, v in values:
        by_id[tid]["value"] = v
    return sorted(by_id.values(), key=lambda t: t["number"])


def _env():
    return dict(os.environ, MUJOCO_GL="egl", PYTHONWARNINGS="ignore")


def test_resume_after_sigkill_finishes_the_study_and_round_trip(tmp_path, run_cli):
    """SIGKILL with trials running and some finished; the same command again: 16 finished trials, each
    once, those finished before the kill unchanged, and the same trials as an uninterrupted tune. Then
    tuned.toml loads (as `run --scenario` loads it) and gives the best trial's objective again on the tuning starts."""
    (tmp_path / "space.toml").write_text(SPACE)
    args = [*TUNE, "--space", "space.toml", "--objective", "space.toml", "--workers", "1"]
    db = tmp_path / "killed" / "study.db"
    proc = subprocess.Popen(
        [sys.executable, "-m", "auv_mujoco.cli", *args, "--out", "killed"],
        cwd=tmp_path,
        env=_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    before = None
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if db.exists():
                try:
                    trials = _trials(db)
                except sqlite3.OperationalError:  # tables not made yet, or locked
                    trials = []
                done = [t for t in trials if t["state"] == "COMPLETE"]
                if len(done) >= 5 and any(t["state"] == "RUNNING" for t in trials):
                    os.kill(proc.pid, signal.SIGKILL)
                    proc.wait()
                    before = _trials(db)
                    break
            time.sleep(0.02)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert before is not None, "the tune finished before it could be killed mid-trial"
    assert proc.returncode == -signal.SIGKILL
    assert any(t["state"] == "RUNNING" for t in before)
    resumed = run_cli(*args, "--out", "killed", timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    after = _trials(db)
    assert [t["number"] for t in after] == list(range(16))
    assert all(t["state"] == "COMPLETE" for t in after)
    for t in before:
        if t["state"] == "COMPLETE":
            assert after[t["number"]] == t
    whole = run_cli(*args, "--out", "whole", timeout=300)
    assert whole.returncode == 0, whole.stderr
    assert _trials(tmp_path / "whole" / "study.db") == after

    # round trip: tuned.toml is a scenario `run` takes, and it reproduces the best trial's objective
    report = json.loads((tmp_path / "killed" / "tune.json").read_text())
    scenario = load_scenario(str(tmp_path / "killed" / "tuned.toml"))
    best = report["best"]
    assert scenario.controller.params.ell == best["params"]["controller.ell"]
    runs = mc.draw_runs(scenario, 3, mc.DrawRanges(), scenario.simulation.seed)
    summaries = mc.run_chunk(mc.make_tasks(scenario, runs, 3, None)[0])["summaries"]
    (value,), _ = tune.parse_objective({"weights": {"distance": 1.0, "itae": 0.01}}).values(summaries)
    assert value == pytest.approx(best["values"][0], rel=1e-12)
    assert min(t["value"] for t in after) == pytest.approx(value, rel=1e-12)


def test_same_seed_same_trials_on_process_and_dask(tmp_path, run_cli):
    pytest.importorskip("distributed")
    (tmp_path / "space.toml").write_text(SPACE)
    args = [
        *TUNE,
        "--trials",
        "8",
        "--space",
        "space.toml",
        "--objective",
        "space.toml",
        "--workers",
        "2",
        "--seed",
        "3",
    ]
    a = run_cli(*args, "--executor", "process", "--out", "process", timeout=300)
    assert a.returncode == 0, a.stderr
    b = run_cli(*args, "--executor", "dask", "--out", "dask", timeout=300)
    assert b.returncode == 0, b.stderr
    ta, tb = _trials(tmp_path / "process" / "study.db"), _trials(tmp_path / "dask" / "study.db")
    assert len(ta) == 8 and ta == tb
    assert len({json.dumps(t["params"], sort_keys=True) for t in ta}) == 8  # eight distinct trials


def test_a_different_tune_on_the_same_study_is_bad_input(tmp_path):
    """Resuming checks the stored configuration: another seed on the same study names what differs."""
    scenario = load_scenario("paper")
    space = {"controller.Tc": {"low": 2.0, "high": 8.0}}
    url = f"sqlite:///{tmp_path / 'study.db'}"
    tune.run_tune(_config(scenario, space, batch=2), 2, url, work=synthetic_chunk)
    with pytest.raises(ScenarioError, match="--study-name = 'tune'.*another seed"):
        tune.run_tune(_config(scenario, space, batch=2, seed=9), 2, url, work=synthetic_chunk)
    result = tune.run_tune(_config(scenario, space, batch=2), 4, url, work=synthetic_chunk)  # the same: it goes on
    assert result.trials_run == 2 and len(tune.complete_trials(result.study)) == 4


# ---------------------------------------------------------------- the tuned comparison
def test_compare_tunes_every_method_alike_and_measures_the_held_out_starts(tmp_path):
    """Three studies of the same budget over the same keys; each method's hand-tuned row is its own
    scenario run here on the held-out starts (draw indices 2, 3 of the same seed)."""
    from auv_mujoco.studies import compare

    scenario = load_scenario("paper", [("simulation.duration", 0.5)])
    space = {"controller.upsilon": {"low": 0.5, "high": 2.0, "scale": "log"}}
    config = _config(scenario, space, n_starts=2, batch=2)
    rep = compare.run_compare(config, 2, f"sqlite:///{tmp_path / 'study.db'}", 2)
    assert list(rep["methods"]) == ["proposed", "reference-1", "reference-2"]
    held = mc.draw_runs(scenario, 2, mc.DrawRanges(), 0, start=2)
    for name, controller in (("proposed", "paper"), ("reference-1", "fixed-time"), ("reference-2", "predefined-pi")):
        m = rep["methods"][name]
        assert m["controller"] == controller and m["trials_complete"] == 2
        assert set(m["params"]) == {"controller.upsilon"}
        raw = controller_alone(scenario).to_dict()  # a tune measures the controller alone (TuneConfig)
        raw["controller"]["name"] = controller  # the [controller] table kept, as the comparison study keeps it
        own = build_scenario(raw)
        summaries = mc.run_chunk(mc.make_tasks(own, held, 2, None)[0])["summaries"]
        assert m["hand"]["distance"] == pytest.approx(
            np.mean([s["distance_to_reference"]["mean"] for s in summaries]), rel=1e-12
        )
        assert m["hand"]["saved"]["r"] == pytest.approx(np.mean([s["saved"]["r"] for s in summaries]), rel=1e-12)
    md = compare.markdown(rep, "t")
    assert "Table 4" in md and "Table 5" in md and "Table 6" in md


def test_cmaes_on_a_pareto_objective_is_bad_input_before_anything_is_written(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text(
        f'[space]\n{SPACE_OK}\n[objective]\nweights = {{itae = 1.0, transmissions = 1.0}}\nmode = "pareto"\n'
    )
    out = tmp_path / "out"
    argv = ["tune", "--space", str(spec), "--objective", str(spec), "--sampler", "cmaes", "--out", str(out)]
    assert cli_main(argv) == 2
    assert "bad input: --sampler = 'cmaes'" in capsys.readouterr().err
    assert not out.exists()
