"""Monte-Carlo, sweeps and the predefined-time study: draws, executors, tables, statistics, errors."""

from __future__ import annotations

import csv
import json
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from test_batch import TRACKING
from test_intervals import Z95

from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.base.intervals import wilson_interval
from auv_mujoco.cli import main as cli
from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import montecarlo as mc
from auv_mujoco.studies import sweep


def _scenario(duration, extra=()):
    return load_scenario(None, TRACKING + [f"simulation.duration={duration}"] + list(extra))


def test_draws_depend_only_on_seed_and_run_index_and_stay_in_range():
    sc = _scenario(0.1)
    ranges = mc.DrawRanges(position=1.5, pitch=0.2, yaw=0.4, velocity=0.1, phase=30.0)
    whole = mc.draw_runs(sc, 10, ranges, seed=7)
    parts = [mc.draw_runs(sc, 4, ranges, seed=7, start=0), mc.draw_runs(sc, 6, ranges, seed=7, start=4)]
    for key in ("eta0", "nu0", "seed", "phase", "index"):
        np.testing.assert_array_equal(getattr(whole, key), np.concatenate([getattr(p, key) for p in parts]))
    eta_nom = np.array(sc.initial.eta)
    dev = np.abs(whole.eta0 - eta_nom)
    assert np.all(dev[:, :3] <= 1.5) and np.all(dev[:, 3] <= 0.2) and np.all(dev[:, 4] <= 0.4)
    assert np.all(np.abs(whole.nu0 - np.array(sc.initial.nu)) <= 0.1)
    assert np.all((whole.phase >= 0) & (whole.phase < 30.0))
    assert len(set(whole.seed.tolist())) == 10  # independent Delta streams
    # a different study seed gives different draws
    assert not np.allclose(mc.draw_runs(sc, 10, ranges, seed=8).eta0, whole.eta0)


def test_bad_draw_keys_are_scenario_errors():
    with pytest.raises(ScenarioError, match="did you mean 'position'"):
        mc.parse_draws(["positon=1"])
    with pytest.raises(ScenarioError, match="draw.yaw"):
        mc.parse_draws(["yaw=-1"])


def _table(study):
    return mc.rows(study.runs, study.summaries)


def test_results_identical_for_one_and_two_workers_and_any_executor():
    sc = _scenario(0.4)
    one = mc.run_montecarlo(sc, 5, seed=1, workers=1, chunk_size=2)
    two = mc.run_montecarlo(sc, 5, seed=1, workers=2, chunk_size=2)
    assert _table(one) == _table(two)  # exact: the chunks and seeds do not depend on the workers
    with ThreadPoolExecutor(2) as pool:  # any concurrent.futures.Executor
        threads = mc.run_montecarlo(sc, 5, seed=1, executor=pool, chunk_size=2)
    assert _table(threads) == _table(one)
    # (They may depend on the chunk size: numpy's SIMD kernels can round an
    # element differently by its position in the array, and the closed loop
    # amplifies one ulp; the chunk size is part of a study's definition.)


def _read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _num(text):
    return None if text == "" else float(text)


def test_montecarlo_cli_summary_matches_its_csv(tmp_path, capsys):
    out = tmp_path / "mc"
    rc = cli.main(
        ["montecarlo", "--runs", "6", "--workers", "1", "--seed", "4", "--no-progress", "--out", str(out)]
        + sum(
            (
                ["--set", s]
                for s in TRACKING
                + [
                    "simulation.duration=1.0",
                    "controller.Tc=0.5",
                    # without the limits and the pitch
                    # guard some of these draws fail
                    "controller.virtual_control.alpha_limits=[inf,inf,inf]",
                    "controller.virtual_control.pitch_limit=inf",
                ]
            ),
            [],
        )
    )
    assert rc == 0
    rows = _read_csv(out / "runs.csv")
    stats = json.loads((out / "summary.json").read_text())
    assert len(rows) == 6 == stats["runs"]
    for figure in ("settling_time.png", "success_geometry.png"):  # drawn into --out with the tables
        assert (out / figure).stat().st_size > 10_000, figure
    completed = [r for r in rows if r["completed"] == "true"]
    assert stats["completed"] == len(completed)
    assert stats["success_rate"] == pytest.approx(len(completed) / 6, abs=0)
    assert 0 < len(completed) < 6  # the draws give both outcomes, so both paths are checked
    fails = {}
    for r in rows:
        if r["completed"] != "true":
            fails[r["failure.channel"]] = fails.get(r["failure.channel"], 0) + 1
    assert stats["failures_by_channel"] == fails
    for col in (
        "mean_abs_error.rho",
        "settling_time.theta",
        "distance_to_reference.max_after_tc",
        "control_energy.u",
        "triggers.q",
    ):
        pairs = [(_num(r[col]), int(r["run"])) for r in completed if r[col] != ""]
        values = [v for v, _ in pairs]
        x = np.array(values)
        m = stats["metrics"][col]
        assert m["count"] == x.size
        # CSV floats are repr()s (exact round trip); only the summation order differs
        assert m["mean"] == pytest.approx(x.mean(), rel=1e-12)
        if x.size > 1:
            assert m["std"] == pytest.approx(x.std(ddof=1), rel=1e-9)
        else:
            assert m["std"] is None
        assert m["p50"] == pytest.approx(np.median(x), rel=1e-12)
        assert m["p95"] == pytest.approx(np.percentile(x, 95), rel=1e-12)
        assert m["max"] == max(values)
        assert pairs[int(np.argmax(x))][1] == m["max_run"]  # ties: both take the first
    worst = max(completed, key=lambda r: float(r[mc.WORST_KEY]))
    assert stats["worst_case"]["run"] == int(worst["run"])
    md = (out / "summary.md").read_text()
    assert f"completed: {len(completed)}" in md


@pytest.mark.parametrize(
    "key, value",
    [
        ("controler.Tc", "2"),
        ("controller.Tcc", "2"),
        ("controller.Tc", "-5"),
        ("actuators.limits", "[1, 2]"),
        ("disturbance.scale", "'big'"),
    ],
)
def test_bad_grid_keys_give_the_same_errors_as_set(key, value, capsys):
    base = load_scenario(None)
    with pytest.raises(ScenarioError) as by_set:
        load_scenario(None, [f"{key}={value}"])
    with pytest.raises(ScenarioError) as by_grid:
        sweep.point_scenarios(base, [sweep.parse_axis(f"{key}=[{value}, 2.0]")])
    assert str(by_grid.value) == str(by_set.value)
    # and on the command line: exit 2, the same message, nothing run
    assert cli.main(["run", "--set", f"{key}={value}"]) == 2
    err_run = capsys.readouterr().err.split("bad input: ", 1)[1]
    assert cli.main(["sweep", "--grid", f"{key}=[{value}, 2.0]", "--out", "/nonexistent/never-written"]) == 2
    err_sweep = capsys.readouterr().err.split("bad input: ", 1)[1]
    assert err_sweep == err_run


def test_malformed_grid_key_is_refused_like_set():
    with pytest.raises(ScenarioError) as by_set:
        load_scenario(None, ["trigger=3"])
    with pytest.raises(ScenarioError) as by_grid:
        sweep.parse_axis("trigger=3")
    assert (by_grid.value.value, by_grid.value.allowed) == (by_set.value.value, by_set.value.allowed)
    assert by_grid.value.field == "--grid"


def test_sweep_points_carry_their_values(tmp_path):
    out = tmp_path / "sw"
    rc = cli.main(
        [
            "sweep",
            "--grid",
            "controller.Tc=[0.3, 0.6]",
            "--grid",
            "disturbance.scale=[0, 2]",
            "--runs",
            "2",
            "--workers",
            "1",
            "--no-progress",
            "--out",
            str(out),
        ]
        + sum((["--set", s] for s in TRACKING + ["simulation.duration=0.4"]), [])
    )
    assert rc == 0
    rows = _read_csv(out / "runs.csv")
    stats = json.loads((out / "summary.json").read_text())
    assert len(rows) == 8 and len(stats["points"]) == 4
    for r in rows:
        # the Tc column of the summary comes from each run's own scenario
        assert float(r["Tc"]) == float(r["grid.controller.Tc"])
    # common random numbers: the same draws at every grid point
    by_point = {}
    for r in rows:
        by_point.setdefault((r["grid.controller.Tc"], r["grid.disturbance.scale"]), []).append(
            (r["eta0.x"], r["seed"], r["phase"])
        )
    assert len({tuple(v) for v in by_point.values()}) == 1
    # the disturbance scale acts: scale 0 and 2 give different trajectories
    a = [r["mean_abs_error.rho"] for r in rows if r["grid.disturbance.scale"] == "0"]
    b = [r["mean_abs_error.rho"] for r in rows if r["grid.disturbance.scale"] == "2"]
    assert a != b
    for pt in stats["points"]:
        assert pt["runs"] == 2


def test_pt_study_shares_match_its_csv(tmp_path):
    out = tmp_path / "pt"
    rc = cli.main(
        ["pt-study", "--tc", "[0.5, 1.0]", "--runs", "3", "--workers", "1", "--no-progress", "--out", str(out)]
        + sum((["--set", s] for s in TRACKING + ["simulation.duration=1.5"]), [])
    )
    assert rc == 0
    rows = _read_csv(out / "runs.csv")
    report = json.loads((out / "pt_study.json").read_text())
    for figure in ("pt_study.png", "settling_time.png", "success_geometry.png"):
        assert (out / figure).stat().st_size > 10_000, figure
    for entry in report["table"]:
        tc = entry["Tc"]
        mine = [r for r in rows if float(r["grid.controller.Tc"]) == tc]
        settled = 0
        for r in mine:
            ts = [_num(r[f"settling_time.{k}"]) for k in ("rho", "theta", "phi")]
            ok = r["completed"] == "true" and all(t is not None and t <= tc for t in ts)
            settled += ok
        assert entry["runs"] == len(mine) == 3
        assert entry["settled_within_tc"] == pytest.approx(settled / 3, abs=0)
        low, high = entry["settled_within_tc_interval"]  # Wilson's, checked in tests/test_intervals.py
        assert low <= settled / 3 <= high and (low, high) == pytest.approx(wilson_interval(settled, 3), abs=0)
        assert 0.0 <= entry["settled_within_2tc"] <= 1.0 and entry["settled_within_2tc"] >= entry["settled_within_tc"]


def test_sweep_with_one_run_per_point_is_auv_track_run_of_each_point():
    from auv_mujoco.engine.simulation import simulate

    base = _scenario(0.3)
    axes = [sweep.parse_axis("controller.Tc=[0.5, 1.0]")]
    result = sweep.run_sweep(base, axes, runs_per_point=1, workers=1)
    for study, point in zip(result.studies, sweep.point_scenarios(base, axes)):
        expected = simulate(point).summary()
        got = study.summaries[0]
        # the same loop on the same scenario: equal to the bit (wall time aside)
        assert {k: v for k, v in got.items() if k != "wall_time_s"} == {
            k: v for k, v in expected.items() if k != "wall_time_s"
        }


def test_statistics_carry_intervals_for_the_success_rate_and_each_median():
    """The success rate's interval is Wilson's (the roots of the score equation, solved here as a
    quadratic in p) and each median's is the order-statistic pair whose ranks exact binomial sums
    give; both reach summary.md.  40 constructed runs, 34 complete."""
    import math

    rng = np.random.default_rng(3)
    values = rng.exponential(2.0, 40)
    table = [
        {
            "run": i,
            "seed": i,
            "completed": i % 6 != 5,
            "failure.channel": None if i % 6 != 5 else "q",
            "failure.time": None if i % 6 != 5 else 1.0,
            mc.WORST_KEY: float(values[i]),
            "settling": float(values[i]),
        }
        for i in range(40)
    ]
    stats = mc.statistics(table)
    n, k = 40, sum(r["completed"] for r in table)
    assert k == 34
    # (k/n - p)^2 = z^2 p (1 - p) / n  <=>  (1 + z^2/n) p^2 - (2 k/n + z^2/n) p + (k/n)^2 = 0
    z = Z95
    roots = np.sort(np.roots([1 + z * z / n, -(2 * k / n + z * z / n), (k / n) ** 2]).real)
    np.testing.assert_allclose(stats["success_interval"], roots, rtol=1e-9)
    assert stats["interval_level"] == 0.95
    # the narrowest ranks (j, m + 1 - j) with P(j <= B <= m - j) >= 0.95, B ~ Binomial(m, 1/2), m = 34 completed
    x = np.sort([r["settling"] for r in table if r["completed"]])
    m = len(x)
    cover = {j: sum(math.comb(m, b) for b in range(j, m - j + 1)) / 2**m for j in range(1, m // 2 + 1)}
    j = max(j for j, c in cover.items() if c >= 0.95)
    assert stats["metrics"]["settling"]["p50_interval"] == [x[j - 1], x[m - j]]
    assert x[j - 1] <= stats["metrics"]["settling"]["p50"] <= x[m - j]
    md = mc.markdown(stats, "t")
    lo, hi = (100 * b for b in roots)
    assert f"95 % interval {lo:.1f} – {hi:.1f} %" in md
    assert f"{mc._fmt(x[j - 1])} – {mc._fmt(x[m - j])}" in md


def test_statistics_of_too_few_runs_give_no_median_interval():
    """Five runs cannot bound a median at 95 % (coverage of [min, max] is 1 - 2^-4): null, '-' in the table."""
    table = [
        {"run": i, "seed": i, "completed": True, "failure.channel": None, "failure.time": None, "x": float(i)}
        for i in range(5)
    ]
    stats = mc.statistics(table)
    assert stats["metrics"]["x"]["p50_interval"] == [None, None]
    assert stats["success_interval"][1] == 1.0
    json.dumps(stats, allow_nan=False)  # what save_outputs writes
    row = next(line for line in mc.markdown(stats, "t").splitlines() if line.startswith("| x |"))
    assert row.split(" | ")[10] == "-"


def test_sweep_table_brackets_each_points_success_interval():
    """A point with 9 of 10 runs complete reads '90.0 % (60–98)': Wilson's 95 % interval, in whole %."""
    table = [
        {
            "run": i,
            "seed": i,
            "completed": i != 3,
            "failure.channel": "q" if i == 3 else None,
            "failure.time": 1.0 if i == 3 else None,
        }
        for i in range(10)
    ]
    point = {"values": {"controller.Tc": 5.0}, **mc.statistics(table)}
    md = sweep.markdown({"axes": {"controller.Tc": [5.0]}, "points": [point]}, "t")
    lo, hi = wilson_interval(9, 10)
    assert (round(100 * lo), round(100 * hi)) == (60, 98)  # 0.5958 and 0.9821, from the closed form
    assert "| 5.0 | 10 | 90.0 % (60–98) |" in md


def test_initial_geometry_of_known_starts():
    """A start d behind p_h(0) on the path's tangent, nose along the tangent: distance d, along-track offset
    -d, angle 0; turned about the vertical by a from there, the angle to p_h(0) is a (a level tangent)."""
    sc = _scenario(0.1)
    ref = sc.reference.sample(0.0)
    tangent = np.array(ref.dp) / np.linalg.norm(ref.dp)
    for d in (0.5, 3.0):
        p = np.array(ref.p) - d * tangent
        psi = float(np.arctan2(tangent[1], tangent[0]))
        theta = float(-np.arcsin(tangent[2]))
        row = {"eta0.x": p[0], "eta0.y": p[1], "eta0.z": p[2], "eta0.theta": theta, "eta0.psi": psi}
        dist, along, angle = mc.initial_geometry(row, sc)
        assert dist == pytest.approx(d, rel=1e-12) and along == pytest.approx(-d, rel=1e-12)
        assert angle == pytest.approx(0.0, abs=1e-6)
        if abs(tangent[2]) < 1e-12:
            row["eta0.psi"] = psi + 0.7
            assert mc.initial_geometry(row, sc)[2] == pytest.approx(0.7, abs=1e-9)
