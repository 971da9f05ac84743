"""Summary metrics and the results file, on a synthetic Results with known content.

Expected values are computed here with numpy from the definitions in the
issue and ``metrics.py``'s docstring (errors are delta = (rho_e - rho_d,
theta_e, phi_e); "after T_c" is t >= T_c; saved = 1 - triggers/samples),
not by calling the metric functions.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from auv_mujoco.controllers.paper import PaperController
from auv_mujoco.engine.results import Results, column_layout

DT = 0.01
N = 1001  # t = 0 ... 10 s


def put(log, layout, name, values):
    log[:, layout.slice(name)] = values


@pytest.fixture
def synthetic(paper):
    rng = np.random.default_rng(0)
    layout = column_layout(PaperController.DIAGNOSTICS)
    log = np.zeros((N, layout.width))
    t = np.arange(N) * DT
    put(log, layout, "time", t)
    scenario = paper.to_dict()
    scenario["simulation"]["dt"] = DT
    scenario["controller"]["Tc"] = 4.0
    decay = np.exp(-t)[:, None]
    delta = np.array([2.0, -0.5, 0.3]) * decay + 0.01 * rng.standard_normal((N, 3))
    put(log, layout, "delta", delta)
    bound = np.full((N, 3), 1.0)
    bound[:, 0] = 1.5  # rho: |delta| = 2 > 1.5 at the start -> a few violations
    put(log, layout, "bound", bound)
    pos = rng.standard_normal((N, 3))
    ref = pos + np.array([3.0, 4.0, 0.0]) * decay + np.array([0.0, 0.0, 0.2])
    eta = np.zeros((N, 5))
    eta[:, :3] = pos
    eta[:, 4] = np.linspace(0.0, 3 * np.pi, N)  # 1.5 turns of yaw
    nu = np.zeros((N, 5))
    nu[:, 0] = np.sin(3 * t)  # reversing half the time
    put(log, layout, "eta", eta)
    put(log, layout, "nu", nu)
    put(log, layout, "reference", ref)
    fired = rng.random((N, 3)) < np.array([0.5, 0.1, 0.02])
    fired[0] = True
    put(log, layout, "triggered", fired.astype(float))
    sat = rng.random((N, 3)) < np.array([0.3, 0.0, 0.05])
    put(log, layout, "saturated", sat.astype(float))
    applied = rng.uniform(-100, 100, (N, 3))
    put(log, layout, "applied", applied)
    res = Results(log=log, layout=layout, scenario=scenario, failure=None, wall_time_s=1.25, plant="AnalyticPlant")
    return res, dict(t=t, delta=delta, bound=bound, pos=pos, ref=ref, eta=eta, nu=nu, fired=fired, sat=sat)


def test_error_metrics(synthetic):
    res, x = synthetic
    s = res.summary()
    t, delta = x["t"], x["delta"]
    after = t >= 4.0
    for i, key in enumerate(("rho", "theta", "phi")):
        assert math.isclose(s["mean_abs_error"][key], np.mean(np.abs(delta[:, i])), rel_tol=1e-12)
        assert math.isclose(s["max_abs_error_after_tc"][key], np.max(np.abs(delta[after, i])), rel_tol=1e-12)
    # settling time: last time |delta| exceeds the band (metrics.settle_band)
    band = res.scenario["metrics"]["settle_band"]
    for i, key in enumerate(("rho", "theta", "phi")):
        outside = np.flatnonzero(np.abs(delta[:, i]) > band[i])
        expect = 0.0 if outside.size == 0 else t[outside[-1]]
        assert s["settling_time"][key] == pytest.approx(expect, abs=1e-12)
        assert s["settling_time"][key] > 0.5  # the synthetic errors start outside every band
    assert s["bound_violations"] == int(np.sum(np.abs(delta) >= x["bound"]))
    assert s["bound_violations"] > 0


def test_trigger_saturation_and_motion_metrics(synthetic):
    res, x = synthetic
    s = res.summary()
    t = x["t"]
    after = t >= 4.0
    for i, ch in enumerate("uqr"):
        assert s["triggers"][ch] == int(x["fired"][:, i].sum())
        assert math.isclose(s["saved"][ch], 1 - x["fired"][:, i].sum() / N, rel_tol=1e-12)
        assert math.isclose(s["saturated_fraction"][ch], x["sat"][:, i].mean(), rel_tol=1e-12, abs_tol=0)
    assert math.isclose(s["reverse_fraction_after_tc"], np.mean(x["nu"][after, 0] < 0), rel_tol=1e-12)
    assert math.isclose(s["net_yaw_turns"], 1.5, rel_tol=1e-12)
    dist = np.sqrt(np.sum((x["pos"] - x["ref"]) ** 2, axis=1))
    d = s["distance_to_reference"]
    assert math.isclose(d["mean"], dist.mean(), rel_tol=1e-12)
    assert math.isclose(d["mean_after_tc"], dist[after].mean(), rel_tol=1e-12)
    assert math.isclose(d["max_after_tc"], dist[after].max(), rel_tol=1e-12)
    assert s["samples"] == N and s["completed"] is True and s["failure"] is None


def test_literal_reading_counts_violations_on_the_starting_side(synthetic):
    # One-sided reading (NOTES 8): a negative varpi with delta < varpi is *inside*; the violation is
    # delta crossing varpi (margin varpi - delta changing sign), counted here by hand.
    res, x = synthetic
    res.scenario["controller"]["bound"]["transform"] = "literal"
    delta = res["delta"]
    bound = np.where(delta[0] < 0, -1.0, 1.0) * 1.0 * np.ones_like(delta)
    bound[:, 0] = 1.5
    res.log[:, res.layout.slice("bound")] = bound
    margin = bound - delta
    expect = int(np.sum(margin * np.sign(margin[0]) <= 0))
    assert res.summary()["bound_violations"] == expect


def test_no_sample_after_tc_gives_null_not_nan(synthetic):
    res, _ = synthetic
    res.scenario["controller"]["Tc"] = 1e6
    s = res.summary()
    assert s["max_abs_error_after_tc"] == {"rho": None, "theta": None, "phi": None}
    assert s["distance_to_reference"]["mean_after_tc"] is None
    assert s["reverse_fraction_after_tc"] is None
    json.dumps(s, allow_nan=False)  # raises on NaN / inf


def test_nan_in_log_never_reaches_the_summary(synthetic):
    res, _ = synthetic
    res.log[-1, res.layout.slice("delta")] = np.nan
    json.dumps(res.summary(), allow_nan=False)


def test_save_load_round_trip(tmp_path, synthetic):
    res, _ = synthetic
    res.failure = {"time": 9.99, "channel": "q", "reason": "transform (24) singular"}
    res.save(tmp_path / "run")
    for f in ("results.npz", "scenario.toml", "summary.json"):
        assert (tmp_path / "run" / f).exists()
    back = Results.load(tmp_path / "run")
    assert np.array_equal(back.log, res.log)
    assert back.layout == res.layout
    assert back.failure == res.failure and back.plant == res.plant
    assert back.scenario == res.scenario
    assert back.summary() == res.summary()
    saved = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert saved["failure"] == res.failure and saved["completed"] is False
    with np.load(tmp_path / "run" / "results.npz") as data:
        assert np.array_equal(data["delta"], res["delta"])
        assert np.array_equal(data["trigger_instants_u"], res.time[res["triggered"][:, 0] > 0.5])


def test_completed_run_never_leaves_its_bound(repaired):
    # Invariant: the controller stops the run when the transform's margin closes, so a completed
    # (symmetric-reading) run has |delta| < varpi at every logged sample and 0 violations.
    from auv_mujoco.engine.simulation import simulate

    res = simulate(repaired.with_overrides(["simulation.duration=0.5"]))
    assert res.completed
    assert np.all(np.abs(res["delta"]) < res["bound"])
    s = res.summary()
    assert s["bound_violations"] == 0
    # closed-loop trigger: events only at samples, so inter-event times are >= dt
    dt = repaired.simulation.dt
    for i, ch in enumerate("uqr"):
        gaps = np.diff(res.trigger_instants(i))
        assert gaps.size == 0 or gaps.min() >= dt * (1 - 1e-9)
        iet = s["inter_event_time"][ch]["min"]
        assert iet is None or math.isclose(iet, gaps.min(), rel_tol=1e-12)


def test_keys_columns_and_dataframe(synthetic):
    """keys() are the series; to_dataframe has a column per log column but time (the index), named
    series.component, each equal to the series' column; a REMUS layout's extra series are named too."""
    pd = pytest.importorskip("pandas", reason="pandas is the optional extra [pandas]")
    res, data = synthetic
    assert res.keys() == res.layout.names and res.keys()[:3] == ("time", "eta", "nu")
    frame = res.to_dataframe()
    assert frame.shape == (N, res.layout.width - 1) and frame.index.name == "time"
    np.testing.assert_array_equal(frame.index.to_numpy(), data["t"])
    for i, part in enumerate(("x", "y", "z", "theta", "psi")):
        np.testing.assert_array_equal(frame[f"eta.{part}"].to_numpy(), data["eta"][:, i])
    for i, ch in enumerate("uqr"):
        np.testing.assert_array_equal(frame[f"delta.{ch}"].to_numpy(), data["delta"][:, i])
        np.testing.assert_array_equal(frame[f"triggered.{ch}"].to_numpy(), data["fired"][:, i].astype(float))
    assert frame.columns[-1] == "uncertainty.g" and frame.attrs["failure"] is None and frame.attrs["Tc"] == 4.0
    assert isinstance(frame, pd.DataFrame)
    from auv_mujoco.engine.results import REMUS_SERIES

    names = column_layout(PaperController.DIAGNOSTICS, REMUS_SERIES).column_names()
    assert len(names) == len(set(names)) == column_layout(PaperController.DIAGNOSTICS, REMUS_SERIES).width
    assert names[-6:] == tuple(f"actuator_{k}.{p}" for k in ("command", "actual") for p in ("delta_r", "delta_s", "n"))


def test_every_column_name_is_documented():
    """docs/results.md names the series and the components of every column of the paper and REMUS layouts."""
    from pathlib import Path

    from auv_mujoco.core.layout import COMPONENTS
    from auv_mujoco.engine.results import REMUS_SERIES

    text = (Path(__file__).resolve().parents[1] / "docs" / "results.md").read_text()
    section = text.split("## The Python API: series and columns", 1)[1].split("\n## ", 1)[0]
    for name in column_layout(PaperController.DIAGNOSTICS, REMUS_SERIES).names:
        assert f"`{name}`" in section, name
    for name, parts in COMPONENTS.items():
        for part in parts:
            assert f"`{name}.{part}`" in section or f"`.{part}`" in section, (name, part)
