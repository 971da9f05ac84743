"""``auv-track compare --what triggers`` (docs/tune.md, "The triggers tuned alike"): Table 6's trigger
families tuned with the same objective, budget, starts and seed, the objective's constraints bounded by
the hand-set paper trigger.

A synthetic run (the same plumbing: spaces, objective, constraints, storage, sampler; only the
simulation replaced) for the constraint and the starts; the CLI on 1-s runs of two starts for the rest.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from auv_mujoco.cli.main import main as cli_main
from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import compare, tune
from auv_mujoco.studies import montecarlo as mc

pytest.importorskip("optuna")

SEEN: list = []  # the starts of every chunk the synthetic work ran (in this process: no executor)


def threshold_chunk(task):
    """A stand-in for run_chunk on a trigger's pitch threshold thr (the paper's j[1], the baselines'
    m[1]): the share of samples that transmit 0.5 / (1 + thr) falls with it and the ITAE of rho,
    thr / 4 (the paper's) or thr / 5 (the baselines') plus a start's 0.01 x0^2, grows with it; the distance
    is the same for every threshold."""
    trig = task["scenario"]["trigger"]
    thr = float((trig["j"] if "j" in trig else trig["m"])[1])
    slope = 4.0 if "j" in trig else 5.0
    eta0 = np.asarray(task["runs"]["eta0"])
    SEEN.append(eta0.copy())
    send = 0.5 / (1.0 + thr)
    summaries = []
    for x in eta0[:, 0]:
        summaries.append(
            {
                "completed": True,
                "distance_to_reference": {"mean": 0.3, "mean_after_tc": 0.2, "max_after_tc": 0.4},
                "mean_abs_error": {"rho": 0.1, "theta": 0.0, "phi": 0.0},
                "itae": {"rho": thr / slope + 0.01 * float(x) ** 2, "theta": 0.0, "phi": 0.0},
                "control_energy": {"u": 1.0, "q": 0.0, "r": 0.0},
                "saturated_fraction": {"u": 0.0, "q": 0.0, "r": 0.0},
                "saved": {"u": 1.0 - send, "q": 1.0 - send, "r": 1.0 - send},
            }
        )
    return {"summaries": summaries}


def _config(scenario, objective, n_starts=3, batch=4):
    return tune.TuneConfig(
        scenario=scenario.to_dict(),
        dims=[],
        objective=tune.parse_objective(objective),
        ranges=mc.DrawRanges(),
        n_starts=n_starts,
        seed=0,
        batch=batch,
        source=scenario.source,
    )


def test_a_family_saves_most_within_the_hand_set_paper_triggers_tracking(tmp_path):
    """transmissions fall and ITAE grows with the threshold: within the hand-set paper trigger's ITAE
    (its j[1] = 10.5 at slope 4, so m[1] <= 13.125 at the baselines' slope 5, computed here) the optimum is
    m[1] = 13.125, while the unconstrained one is the top of the range (20) and the hand-set m[1] = 10.5 (trial
    0).  The tuned trial meets the bound, is the least-transmitting of the trials that do, and lies within
    10 % below 13.125 after 32 trials (the test is of the plumbing, not of the sampler: a random search
    would land there about two times in three); every trial's constraint values are stored where the
    sampler reads them.  The second reading, within the family's own hand-set tracking, is m[1] <= 10.5."""
    import optuna
    from optuna.trial import TrialState

    scenario = load_scenario("paper", [("simulation.duration", 1.0)])
    spaces = compare.parse_trigger_spaces(
        {"fixed-threshold": {"trigger.m[1]": {"low": 1.0, "high": 20.0, "scale": "log"}}}, scenario
    )
    config = _config(scenario, {"weights": {"transmissions": 1.0}, "constraints": ["itae", "distance"]})
    url = f"sqlite:///{tmp_path / 'study.db'}"
    rep = compare.run_compare_triggers(config, spaces, 32, url, 2, work=threshold_chunk)
    starts = mc.draw_runs(scenario, 3, mc.DrawRanges(), 0).eta0[:, 0]
    assert rep["bounds"]["itae"] == pytest.approx(np.mean(10.5 / 4.0 + 0.01 * starts**2), rel=1e-12)
    assert rep["bounds"]["distance"] == pytest.approx(0.3, rel=1e-12)
    fam = rep["families"]["fixed-threshold"]
    trials = optuna.load_study(study_name="trigger-fixed-threshold", storage=url).get_trials(
        states=(TrialState.COMPLETE,)
    )
    key, best = "trigger.m[1]", 10.5 * 5.0 / 4.0
    assert len(trials) == 32 and fam["trials_complete"] == 32
    assert trials[0].params == {key: 10.5} and fam["hand_enqueued"]  # the hand-set is trial 0
    feasible = [t for t in trials if t.params[key] <= best]
    assert any(t.params[key] > best for t in trials)  # the constraint mattered
    assert fam["tuned_feasible"] and fam["params"][key] <= best
    assert fam["best_trial"] == min(feasible, key=lambda t: t.values[0]).number
    assert fam["params"][key] > best * 0.9
    # optuna >= 5: one system attribute per constraint; 3.6 and 4: a list under "constraints"
    stored = [t.system_attrs.get("constraints:itae", (t.system_attrs.get("constraints") or [None])[0]) for t in trials]
    assert all(c is not None for c in stored)
    for t, c in zip(trials, stored, strict=True):
        assert (c <= 1e-12) == (t.params[key] <= best + 1e-9)
    own = [t for t in trials if t.params[key] <= 10.5]
    assert fam["own"]["trial"] == min(own, key=lambda t: t.values[0]).number and fam["own"]["params"][key] <= 10.5
    assert fam["hand"]["within_reference"] == {"itae": True, "distance": True}  # 10.5 / 5 < 10.5 / 4


def test_held_out_starts_are_disjoint_from_the_tuning_starts_which_every_family_shares(tmp_path):
    """Every tuning chunk (3 starts) of every family sees the same starts; every held-out chunk (4 starts)
    the same other ones; no start is in both."""
    scenario = load_scenario("paper", [("simulation.duration", 1.0)])
    spaces = compare.parse_trigger_spaces(
        {
            "paper": {"trigger.j[1]": {"low": 1.0, "high": 20.0}},
            "fixed-threshold": {"trigger.m[1]": {"low": 1.0, "high": 20.0}},
            "dynamic-threshold": {"trigger.lam": {"low": 0.1, "high": 10.0}},
        },
        scenario,
    )
    config = _config(scenario, {"weights": {"transmissions": 1.0}, "constraints": ["itae"]}, batch=2)
    SEEN.clear()
    compare.run_compare_triggers(config, spaces, 2, f"sqlite:///{tmp_path / 'study.db'}", 4, work=threshold_chunk)
    tuning = [s for s in SEEN if s.shape[0] == 3]
    held = [s for s in SEEN if s.shape[0] == 4]
    # the reference's bound, then per family 2 trials and the hand-set on the tuning starts; held out: the
    # reference (the paper family's hand-set), each family's tuned, the baselines' hand-set, and the
    # baselines' trial at their own tracking where it is not the tuned one
    assert len(tuning) == 1 + 3 * 3 and 1 + 3 + 2 <= len(held) <= 1 + 3 + 2 + 2
    assert all(np.array_equal(s, tuning[0]) for s in tuning)
    assert all(np.array_equal(s, held[0]) for s in held)
    assert not any(np.allclose(a, b) for a in tuning[0] for b in held[0])


BAD = [
    ('[space.periodic]\n"trigger.every" = {low = 1, high = 9}', "", "space.periodic"),
    ('[space.fixed-threshold]\n"trigger.mu0" = {low = 0.01, high = 0.1}', "", "space.fixed-threshold.trigger.mu0"),
    ('[space.paper]\n"controller.Tc" = {low = 2, high = 8}', "", "space.paper.controller.Tc"),
    ('[space.paper]\n"trigger.mu0" = {low = 0.01, high = 1.5}', "", "space.paper.trigger.mu0.high"),
    (
        '[space.dynamic-threshold]\n"trigger.lam" = {low = 1, high = 2, step = 1}',
        "",
        "space.dynamic-threshold.trigger.lam.step",
    ),
    ('[space.paper]\n"trigger.j[1]" = {low = 1, high = 2}', 'constraints = ["itea"]', "objective.constraints"),
]


@pytest.mark.parametrize("space, objective, key", BAD)
def test_a_bad_trigger_space_is_exit_2_naming_the_key(tmp_path, capsys, space, objective, key):
    spec = tmp_path / "spec.toml"
    spec.write_text(f"{space}\n\n[objective]\nweights = {{transmissions = 1.0}}\n{objective}\n")
    out = tmp_path / "out"
    argv = ["compare", "--what", "triggers", "--space", str(spec), "--objective", str(spec), "--out", str(out)]
    assert cli_main([*argv, "--trials", "2", "--no-progress"]) == 2
    assert f"bad input: {key} = " in capsys.readouterr().err
    assert not out.exists()  # nothing written


def test_the_cli_writes_table_6_and_the_figure(tmp_path, capsys):
    """Two families, two trials each on 1-s runs: the report names both, hand-set and tuned, and the
    baseline also at its own hand-set tracking."""
    spec = tmp_path / "spec.toml"
    spec.write_text(
        '[space.paper]\n"trigger.j[1]" = {low = 2.0, high = 12.0}\n'
        '[space.fixed-threshold]\n"trigger.m[1]" = {low = 2.0, high = 12.0}\n'
        '[objective]\nweights = {transmissions = 1.0}\nconstraints = ["itae"]\n'
    )
    out = tmp_path / "out"
    argv = ["compare", "--what", "triggers", "--space", str(spec), "--objective", str(spec), "--out", str(out)]
    argv += ["--trials", "2", "--batch", "2", "--starts", "2", "--duration", "1", "--holdout", "2"]
    assert cli_main([*argv, "--workers", "1", "--no-progress"]) == 0
    rep = json.loads((out / "triggers.json").read_text())
    assert list(rep["families"]) == ["paper", "fixed-threshold"]
    assert rep["holdout"] == {"starts": 2, "first_index": 2}
    md = (out / "triggers.md").read_text()
    tuned = md.count("| tuned at the paper's tracking |") + md.count("| tuned: the nearest to the paper's tracking |")
    assert md.count("| hand-set |") == 2 and tuned == 2
    assert md.count("| tuned at its own hand-set tracking |") == 1  # the baseline's: the paper's is the same
    assert (out / "triggers.png").stat().st_size > 0


def test_dominated_by_matches_a_brute_force_check():
    rng = np.random.default_rng(3)
    points, others = rng.integers(0, 4, (40, 3)).astype(float), rng.integers(0, 4, (25, 3)).astype(float)

    def dominated(p):
        return any(all(o <= p) and any(o < p) for o in others)

    assert compare.dominated_by(points, others).tolist() == [dominated(p) for p in points]
    assert not compare.dominated_by(points, points[:0]).any()


def test_another_reference_family_bounds_every_family_by_its_hand_set(tmp_path, capsys):
    """--reference fixed-threshold: the bound is the fixed threshold's hand-set ITAE (m[1] = 10.5 at slope
    5, computed here), and the paper family's tuned trial meets it; --reference without --what triggers
    is bad input."""
    scenario = load_scenario("paper", [("simulation.duration", 1.0)])
    spaces = compare.parse_trigger_spaces({"paper": {"trigger.j[1]": {"low": 1.0, "high": 20.0}}}, scenario)
    config = _config(scenario, {"weights": {"transmissions": 1.0}, "constraints": ["itae"]}, batch=4)
    url = f"sqlite:///{tmp_path / 'study.db'}"
    rep = compare.run_compare_triggers(
        config, spaces, 8, url, 2, work=threshold_chunk, reference_family="fixed-threshold"
    )
    starts = mc.draw_runs(scenario, 3, mc.DrawRanges(), 0).eta0[:, 0]
    assert rep["reference"] == "fixed-threshold"
    assert rep["bounds"]["itae"] == pytest.approx(np.mean(10.5 / 5.0 + 0.01 * starts**2), rel=1e-12)
    fam = rep["families"]["paper"]
    assert fam["tuned_feasible"] and fam["params"]["trigger.j[1]"] <= 10.5 * 4.0 / 5.0
    argv = ["compare", "--space", "x.toml", "--reference", "paper", "--out", str(tmp_path / "out")]
    assert cli_main(argv) == 2
    assert "bad input: --reference = 'paper'" in capsys.readouterr().err
