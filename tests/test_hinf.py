"""The H-infinity measurement (auv_mujoco/studies/hinf.py, `auv-track hinf`).

The L2-gain computation is checked on linear systems whose H-infinity norm
is known in closed form (simulated here by scipy's lsim, not by our plant);
the disturbance families against their definitions; Z and the lumped f of
(8) against independent computations from the logged signals.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import signal

from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import hinf


def lsim_gain(system, fam, horizon, dt=0.002, entry=0):
    """|y|_2 / |w|_2 of a SISO system from rest, driven by entry `entry` of the family."""
    t = np.arange(0.0, horizon, dt)
    w = hinf.disturbance_series(fam, t)[:, entry]
    _, y, _ = signal.lsim(system, w, t)
    return hinf.l2_gain(y, w, dt)


FIRST_ORDER_A = 0.8  # G(s) = 1 / (s + a): |G(j w)| = 1 / sqrt(a^2 + w^2), H-inf norm 1 / a


@pytest.mark.parametrize(
    "fam",
    [hinf.Family("sine", 1.0, frequency=w) for w in (0.1, 0.8, 3.0)]
    + [
        hinf.Family("step", 2.0, start=5.0),
        hinf.Family("noise", 1.0, frequency=2.0, seed=3),
        hinf.Family("paper", 1.0),
    ],
    ids=lambda f: f.label,
)
def test_no_family_exceeds_the_hinf_norm_of_a_first_order_lag(fam):
    g = lsim_gain(signal.lti([1.0], [1.0, FIRST_ORDER_A]), fam, 120.0)
    # finite horizon from rest: the gain is at most the H-inf norm (lsim's error ~1e-4)
    assert g <= (1.0 + 1e-3) / FIRST_ORDER_A, g


@pytest.mark.parametrize("w", [0.2, 1.0, 4.0])
def test_sine_gain_approaches_the_frequency_response(w):
    g = lsim_gain(signal.lti([1.0], [1.0, FIRST_ORDER_A]), hinf.Family("sine", 3.0, frequency=w), 400.0)
    exact = 1.0 / math.hypot(FIRST_ORDER_A, w)
    # the start-up transient of x' = -a x + w decays in ~1/a s out of 400 s: 2 % covers it
    assert g == pytest.approx(exact, rel=0.02)


def test_sine_sweep_finds_the_resonant_peak_of_a_second_order_system():
    zeta, wn = 0.1, 2.0
    sys2 = signal.lti([wn * wn], [1.0, 2 * zeta * wn, wn * wn])
    peak = 1.0 / (2 * zeta * math.sqrt(1 - zeta * zeta))  # at w_r = wn sqrt(1 - 2 zeta^2)
    wr = wn * math.sqrt(1 - 2 * zeta * zeta)
    sweep = {w: lsim_gain(sys2, hinf.Family("sine", 1.0, frequency=w), 300.0) for w in (0.5, 1.0, wr, 3.0, 6.0)}
    assert sweep[wr] == pytest.approx(peak, rel=0.03)
    assert max(sweep.values()) == sweep[wr]
    assert all(g <= peak * (1 + 1e-3) for g in sweep.values())


def test_noise_is_band_limited_with_the_stated_rms_and_only_on_its_channels():
    fam = hinf.Family("noise", 5.0, frequency=3.0, seed=7)
    dt = 0.01
    t = np.arange(0.0, 2 * math.pi * 32 / 3.0 * 20, dt)  # 20 periods of the lowest component
    w = hinf.disturbance_series(fam, t)
    assert np.all(w[:, [1, 2]] == 0.0)
    for i in hinf.ACTUATED:
        x = w[:, i]
        assert math.sqrt(np.mean(x * x)) == pytest.approx(5.0, rel=0.02)
        spec = np.abs(np.fft.rfft(x)) ** 2
        freqs = 2 * math.pi * np.fft.rfftfreq(x.size, dt)
        assert spec[freqs > 3.0 * 1.05].sum() < 1e-6 * spec.sum()
    assert not np.allclose(w[:, 0], w[:, 3])  # each entry its own phases


def test_step_and_sine_definitions():
    t = np.array([0.0, 0.5, 0.999, 1.0, 3.0])
    step = hinf.disturbance_series(hinf.Family("step", 4.0, start=1.0, channels="all"), t)
    assert np.array_equal(step, np.where(t[:, None] >= 1.0, 4.0, 0.0) * np.ones((1, 5)))
    sine = hinf.disturbance_series(hinf.Family("sine", 2.0, frequency=1.5), t)
    assert np.allclose(sine[:, 0], 2.0 * np.sin(1.5 * t)) and np.all(sine[:, 1:3] == 0)


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"kind": "chirp"}, "family.kind"),
        ({"kind": "sine", "amplitude": 1.0}, "sine.frequency"),
        ({"kind": "step", "amplitude": -1.0}, "step.amplitude"),
        ({"kind": "step", "channels": "v"}, "channels"),
    ],
)
def test_bad_family_names_the_field(kwargs, field):
    from auv_mujoco.base.errors import ScenarioError

    with pytest.raises(ScenarioError) as err:
        hinf.Family(**kwargs)
    assert err.value.field == field


@pytest.fixture(scope="module")
def short():
    return load_scenario("paper", [("simulation.duration", 1.0)])


def test_the_paper_family_through_the_injected_plant_is_the_scenario_run(short):
    """Family('paper', 1) in DisturbedPlant is exactly the scenario's own disturbance model."""
    own = simulate(short)
    injected = simulate(short, plant=hinf.DisturbedPlant(short, hinf.Family("paper", 1.0)))
    assert np.array_equal(own.log, injected.log)


def test_performance_output_is_32_with_its_weights(short):
    res = simulate(short)
    z = hinf.performance_output(res, 2.0, 3.0)
    assert np.array_equal(z[:, [0, 2, 4]], 2.0 * res["xi"])
    assert np.array_equal(z[:, [1, 3, 5]], 3.0 * res["velocity_error"])


def test_lumped_disturbance_without_uncertainty_is_omega_plus_the_actuator_error(short):
    """With Delta = 0, (8) is f_v = omega_v + (tau_s - tau_a); f is the sample's mean (forward difference,
    mid-sample drift), omega here is taken at mid-sample: they agree to O(dt^2) (below 5 mN here)."""
    scen = short.with_overrides([("uncertainty.mode", "none")])
    fam = hinf.Family("sine", 7.0, frequency=2.0)
    res = simulate(scen, plant=hinf.DisturbedPlant(scen, fam))
    omega = hinf.disturbance_series(fam, res.time + 0.5 * scen.simulation.dt)  # mid-sample
    f = hinf.lumped_disturbance(res, scen)
    expected = omega[:, hinf.ACTUATED] + res["applied"] - res["command"]
    k = slice(10, -1)  # after the first samples' large jerk; the last sample repeats the one before
    assert np.allclose(f[k], expected[k], atol=5e-3, rtol=0)
    assert np.max(np.abs(f[k] - expected[k])) > 0  # not the same expression


def test_lumped_disturbance_matches_eq_8_written_out(short):
    """f_u of (8), term by term (omega, the Delta terms, tau_e), with u' from the logged u."""
    res = simulate(short)
    dt = short.simulation.dt
    omega = hinf.disturbance_series(hinf.Family("paper", 1.0), res.time + 0.5 * dt)
    f = hinf.lumped_disturbance(res, short)
    m, d = short.vehicle.m, short.vehicle.d
    dlt = short.uncertainty.delta
    u, v, w, q, r = (res["nu"][:, i] for i in range(5))
    du = np.append(np.diff(u) / dt, 0.0)
    mid = [0.5 * (x[:-1] + x[1:]) for x in (u, v, w, q, r)]
    um, vm, wm, qm, rm = (np.append(x, 0.0) for x in mid)
    tau_e = (res["applied"] - res["command"])[:, 0]
    # (8) at mid-sample, where the forward difference is exact to O(dt^2)
    f_u = omega[:, 0] - d[0] * dlt * um + m[1] * dlt * vm * rm - m[0] * dlt * du - m[2] * dlt * wm * qm + tau_e
    k = slice(10, -1)
    # both at mid-sample: O(dt^2)
    assert np.allclose(f[k, 0], f_u[k], atol=5e-3, rtol=0)


def test_on_trajectory_start_has_zero_initial_los_errors(short):
    eta0, nu0 = hinf.on_trajectory_start(short)
    scen = short.with_overrides([("initial.eta", eta0), ("initial.nu", nu0), ("simulation.duration", 0.01)])
    res = simulate(scen)
    assert np.max(np.abs(res["delta"][0])) < 1e-9
    ref = short.reference.sample(0.0)
    assert nu0[0] == pytest.approx(math.sqrt(sum(x * x for x in ref.dp)))


def test_incremental_gain_of_the_omega_zero_twin_is_zero():
    rec = {
        "family": hinf.Family("sine", 1.0, frequency=1.0),
        "samples": 3,
        "dt": 0.1,
        "z": np.ones((3, 6)),
        "norm_z": 1.0,
        "norm_omega": 2.0,
        "norm_f": 4.0,
        "norm_z_channel": [1.0, 1.0, 1.0],
        "norm_f_channel": [2.0, 0.0, 4.0],
    }
    g = hinf.gains(rec, dict(rec))
    assert g["incremental"] == 0.0 and g["raw"] == 0.5 and g["lumped"] == 0.25
    assert g["lumped_channel"] == [0.5, None, 0.25] and g["lumped_channel_max"] == 0.5


# ------------------------------------------------------------------ the command
@pytest.mark.parametrize(
    "args,named",
    [
        (["--duration", "-1"], "--duration"),
        (["--duration", "nan"], "--duration"),
        (["--workers", "0"], "--workers"),
        (["--set", "controller.upsilon=0"], "controller.upsilon"),
    ],
)
def test_bad_input_exits_2(run_cli, tmp_path, args, named):
    p = run_cli("hinf", "--quick", "--out", str(tmp_path / "o"), *args)
    assert p.returncode == 2, p.stderr
    assert named in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()


def test_quick_command_writes_its_outputs_and_only_them(run_cli, tmp_path):
    out = tmp_path / "o"
    p = run_cli(
        "hinf", "--quick", "--duration", "1.5", "--workers", "1", "--no-progress", "--out", str(out), timeout=600
    )
    assert p.returncode == 0, p.stderr
    assert sorted(x.name for x in out.iterdir()) == ["hinf.csv", "hinf.json", "hinf.md", "hinf.png", "manifest.json"]
    report = json.loads((out / "hinf.json").read_text())
    runs = report["runs"]
    # every disturbed run has its gains (none of the quick runs fails); the quick step starts at 2 s,
    # after this 1.5 s horizon: omega = 0 there, and a gain over a zero disturbance is undefined
    for r in runs:
        if r["family"] == "step":
            assert r["norm_omega"] == 0.0 and r["gain_raw"] is None
        elif r["family"] != "none":
            assert r["norm_omega"] > 0 and r["gain_raw"] is not None and r["gain_lumped"] is not None
    for v in report["verdict"]:
        assert v["gain_incremental_below_upsilon"] == (v["gain_incremental"] < v["upsilon"])
    assert "Largest gain" in (out / "hinf.md").read_text()


def test_summary_says_when_a_gain_reaches_upsilon():
    def row(g, u=1.0):
        return {
            "family": "sine",
            "failure": None,
            "upsilon": u,
            "label": "s",
            "config": "trigger",
            "start": "paper",
            "gain_raw": g,
            "gain_incremental": g / 2,
            "gain_lumped": None,
            "gain_lumped_channel_max": None,
        }

    below = hinf.summary_lines([row(0.5), row(0.04, 0.1)])
    assert "stays below" in below[1] and "50 % of Υ" in below[2]
    above = hinf.summary_lines([row(0.5), row(0.1, 0.1)])
    assert "reach or exceed" in above[1] and "100 % of Υ" in above[2]
