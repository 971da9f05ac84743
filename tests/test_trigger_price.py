"""The trigger's price (auv_mujoco/studies/trigger_price.py, `auv-track triggers`) and the paper trigger's
``transmit = "command"`` option.

The Pareto extraction is checked against a brute-force dominance test
written here; the option against its defining invariants on synthetic
command sequences (no plant) and in the closed loop; its "off" value
against (48) computed here.
"""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from auv_mujoco.base.params import from_table
from auv_mujoco.controllers.base import ControlOutput
from auv_mujoco.controllers.triggers import DynamicRelativeThresholdParams, DynamicRelativeThresholdTrigger
from auv_mujoco.studies import trigger_price as tp

DT = 0.001
SCENARIO = SimpleNamespace(simulation=SimpleNamespace(dt=DT))


# ------------------------------------------------------------------ Pareto front
def brute_front(saved, cost):
    out = set()
    for i in range(len(saved)):
        if not (math.isfinite(saved[i]) and math.isfinite(cost[i])):
            continue
        dominated = any(
            math.isfinite(saved[j])
            and math.isfinite(cost[j])
            and saved[j] >= saved[i]
            and cost[j] <= cost[i]
            and (saved[j] > saved[i] or cost[j] < cost[i])
            for j in range(len(saved))
        )
        if not dominated:
            out.add(i)
    return out


@pytest.mark.parametrize("seed", range(40))
def test_pareto_front_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 30))
    # coarse values make ties in saved, cost or both common
    saved = rng.integers(0, 8, n) / 8.0
    cost = rng.integers(0, 8, n).astype(float)
    if seed % 5 == 0:
        saved[rng.integers(0, n)] = math.nan
    front = tp.pareto_front(saved, cost)
    assert set(front) == brute_front(list(saved), list(cost))
    assert len(front) == len(set(front))
    assert all(saved[a] >= saved[b] for a, b in zip(front, front[1:]))  # by decreasing saved


@pytest.mark.parametrize("seed", range(10))
def test_front_excess_is_one_on_the_front_and_at_least_one_off_it(seed):
    rng = np.random.default_rng(100 + seed)
    saved, cost = list(rng.random(20)), list(rng.random(20) + 0.1)
    front = tp.pareto_front(saved, cost)
    for i in range(20):
        e = tp.front_excess(saved, cost, front, i)
        if i in front:
            assert e == 1.0
        else:
            assert e >= 1.0 - 1e-12


# ------------------------------------------------------------------ transmit = "command"
def out(tau, ve):
    return ControlOutput(tuple(tau), tuple(ve), (), (0.0, 0.0, 0.0))


def trigger(**kw):
    return DynamicRelativeThresholdTrigger(from_table(DynamicRelativeThresholdParams, kw, "trigger"), SCENARIO)


def sequences(n, seed):
    rng = np.random.default_rng(seed)
    taus = np.cumsum(rng.normal(size=(n, 3)) * np.array([4.0, 9.0, 9.0]), axis=0)
    ves = rng.normal(size=(n, 3)) * 0.3
    return taus, ves


@pytest.mark.parametrize("seed", range(5))
def test_command_variant_holds_the_command_of_its_last_event_within_the_threshold(seed):
    trig = trigger(transmit="command", mu0=[0.05, 0.1, 0.2], d_mu=[1.0, 2.0, 0.5])
    p = trig.p
    taus, ves = sequences(3000, seed)
    last = [None, None, None]
    events = 0
    for k in range(taus.shape[0]):
        t = k * DT
        held, fired, mus = trig.update(k, t, out(taus[k], ves[k]))
        for i in range(3):
            mu = p.mu0[i] / (1.0 + p.d_mu[i] * p.mu0[i] * t)  # (51) solved
            assert mus[i] == pytest.approx(mu, rel=1e-12)
            if k == 0:
                assert fired[i]
            elif fired[i]:
                events += 1
                assert abs(taus[k, i] - last[i]) >= mu * abs(taus[k, i]) + p.j[i]  # (50) fired
            else:
                assert abs(taus[k, i] - held[i]) < mu * abs(taus[k, i]) + p.j[i]  # (50) not yet
            if fired[i]:
                last[i] = taus[k, i]
            assert held[i] == last[i]  # (49) with n = tau: the command itself, held
    assert 50 < events < 3 * 3000  # the threshold matters, and events happen


def test_paper_reading_is_eq_48_computed_here():
    trig = trigger()
    assert trig.p.transmit == "paper"
    p = trig.p
    taus, ves = sequences(500, 9)
    held_prev = [0.0, 0.0, 0.0]
    for k in range(500):
        t = k * DT
        held, fired, _ = trig.update(k, t, out(taus[k], ves[k]))
        for i in range(3):
            mu = p.mu0[i] / (1.0 + p.d_mu[i] * p.mu0[i] * t)
            a, b, e2 = ves[k, i] * taus[k, i], ves[k, i] * p.j_bar[i], p.epsilon[i] ** 2
            n = -(1 + mu) * (a * taus[k, i] / math.sqrt(a * a + e2) + b * p.j_bar[i] / math.sqrt(b * b + e2))
            fire = k == 0 or abs(n - held_prev[i]) >= mu * abs(n) + p.j[i]
            assert fired[i] == fire
            expected = n if fire else held_prev[i]
            assert held[i] == pytest.approx(expected, rel=1e-12, abs=1e-12)
            held_prev[i] = held[i]


def test_command_variant_compiled_and_python_engines_agree():
    """The option lives in the compiled trigger kernel; the Python loop calls the same update."""
    from auv_mujoco.engine.simulation import simulate
    from auv_mujoco.schema.scenario import load_scenario

    scen = load_scenario("paper", [("simulation.duration", 1.0), ("trigger.transmit", "command")])
    a, b = simulate(scen, engine="compiled"), simulate(scen, engine="python")
    assert np.array_equal(a.log, b.log)


def test_bad_transmit_value_names_the_field():
    from auv_mujoco.base.errors import ScenarioError

    with pytest.raises(ScenarioError) as err:
        from_table(DynamicRelativeThresholdParams, {"transmit": "tau"}, "trigger")
    assert err.value.field == "trigger.transmit"


def test_command_variant_in_the_closed_loop_sends_the_law_command():
    from auv_mujoco.engine.simulation import simulate
    from auv_mujoco.schema.scenario import load_scenario

    res = simulate(load_scenario("paper", [("simulation.duration", 2.0), ("trigger.transmit", "command")]))
    fired = res["triggered"] > 0.5
    held, cmd, applied = res["held"], res["command"], res["applied"]
    lim = np.array(load_scenario("paper").actuators.limits)
    assert np.array_equal(held[fired], cmd[fired])
    assert np.array_equal(applied, np.clip(held, -lim, lim))
    # between events the held value is the last event's command
    for i in range(3):
        idx = np.maximum.accumulate(np.where(fired[:, i], np.arange(len(fired)), 0))
        assert np.array_equal(held[:, i], cmd[idx, i])


# ------------------------------------------------------------------ grid and rows
def test_grid_has_the_untriggered_point_first_and_exactly_one_paper_point():
    from auv_mujoco.schema.scenario import load_scenario

    pts = tp.grid_points(tp.FULL, tp.table3(load_scenario("paper")))
    assert pts[0].table == {"name": "periodic", "every": 1}
    assert sum(p.paper for p in pts) == 1
    paper = next(p for p in pts if p.paper)
    assert paper.table["j"] == [2.5, 10.5, 10.5] and paper.table["transmit"] == "paper"
    for p in pts:  # every point is a valid scenario
        tp.point_scenario(load_scenario("paper"), p, 1.0)


def _summary(saved, itae, dist, failed=False):
    return {
        "failure": {"time": 1.0} if failed else None,
        "saved": dict(zip("uqr", saved)),
        "itae": dict(zip(("rho", "theta", "phi"), itae)),
        "distance_to_reference": {"mean_after_tc": dist, "max_after_tc": dist},
    }


def test_point_rows_ratio_to_untriggered_and_failed_points_stay_off_the_front():
    pts = [
        tp.Point("periodic", "every 1", {"name": "periodic", "every": 1}),
        tp.Point("periodic", "every 10", {"name": "periodic", "every": 10}),
        tp.Point("paper", "paper", {"name": "paper"}, paper=True),
        tp.Point("fixed-threshold", "fixed", {"name": "fixed-threshold"}),
    ]
    sums = [
        [_summary((0, 0, 0), (1, 2, 4), 0.1)],
        [_summary((0.9,) * 3, (1, 2, 4), 0.1)],
        [_summary((0.99,) * 3, (2, 4, 8), 0.2)],
        [_summary((1.0,) * 3, (1, 1, 1), 0.01, failed=True)],
    ]
    rows = tp.point_rows(pts, sums)
    assert [r["itae_ratio"] for r in rows[:3]] == [1.0, 1.0, 2.0]
    assert rows[3]["failed"] == 1 and not rows[3]["front_itae_ratio"]
    assert [r["front_itae_ratio"] for r in rows[:3]] == [False, True, True]
    v = tp.verdict(rows)
    assert v["on_front_itae_ratio"] and v["paper_saved"] == pytest.approx(0.99)


# ------------------------------------------------------------------ the command
@pytest.mark.parametrize(
    "args,named",
    [
        (["--mc-runs", "-1"], "--mc-runs"),
        (["--duration", "0"], "--duration"),
        (["--mc-duration", "inf"], "--mc-duration"),
        (["--draw", "yaw=-1"], "draw.yaw"),
        (["--set", 'trigger.transmit="tau"'], "trigger.transmit"),
    ],
)
def test_bad_input_exits_2(run_cli, tmp_path, args, named):
    p = run_cli("triggers", "--quick", "--out", str(tmp_path / "o"), *args)
    assert p.returncode == 2, p.stderr
    assert named in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()


def test_quick_command_writes_its_outputs_and_only_them(run_cli, tmp_path):
    out = tmp_path / "o"
    p = run_cli(
        "triggers",
        "--quick",
        "--duration",
        "1",
        "--mc-runs",
        "2",
        "--mc-duration",
        "1",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        str(out),
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    assert sorted(x.name for x in out.iterdir()) == [
        "manifest.json",
        "triggers.csv",
        "triggers.json",
        "triggers.md",
        "triggers.png",
    ]
    report = json.loads((out / "triggers.json").read_text())
    for study in ("paper", "montecarlo"):
        rows = report["points"][study]
        assert rows[0]["label"] == "periodic every 1" and rows[0]["saved"] == 0.0
        assert sum(r["paper"] for r in rows) == 1
        assert study in report["verdict"]


def test_verdict_reports_the_command_variant_and_whether_it_dominates():
    pts = [
        tp.Point("periodic", "every 1", {"name": "periodic", "every": 1}),
        tp.Point("paper", "paper", {"name": "paper"}, paper=True),
        tp.Point("paper-command", "variant", {"name": "paper", "transmit": "command"}, twin=True),
    ]
    sums = [
        [_summary((0, 0, 0), (1, 1, 1), 0.1)],
        [_summary((0.99,) * 3, (3, 3, 3), 0.2)],
        [_summary((0.995,) * 3, (2, 2, 2), 0.3)],
    ]
    v = tp.verdict(tp.point_rows(pts, sums))["variant"]
    assert v["dominates_paper_itae_ratio"] is True and v["dominates_paper_distance"] is False
    # it saves the most, so nothing dominates it on either front
    assert v["on_front_itae_ratio"] is True and v["on_front_distance"] is True
    assert any(
        "dominates the paper's point in ITAE / distance: yes / no" in line
        for line in tp.verdict_lines(tp.point_rows(pts, sums))
    )
