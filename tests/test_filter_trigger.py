"""DSC filter (38)-(40), event trigger (48)-(51), saturation (6), judgment mechanism (23).

Independent values: the filter's error bound from its own ODE (a
comparison argument, below), the trigger quantities re-computed here from
(48)-(51) as NOTES 13 reads them, mu(t) from integrating mu' = -d_mu mu^2
with solve_ivp, and the judgment mechanism's widening from (23)'s formula.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from auv_mujoco.controllers.base import ControlOutput
from auv_mujoco.controllers.dsc_filter import filter_rate
from auv_mujoco.controllers.paper import PaperController
from auv_mujoco.controllers.predefined_time import PredefinedTimeTerm
from auv_mujoco.controllers.saturation import saturate
from auv_mujoco.controllers.triggers import DynamicRelativeThresholdParams, DynamicRelativeThresholdTrigger
from auv_mujoco.engine.simulation import simulate

DT = 1e-3


# --------------------------------------------------------------------------- filter
@pytest.mark.parametrize("kappa", [0.1, 0.02])
def test_filter_follows_smooth_alpha_with_bounded_error(paper, kappa):
    # e = alpha - alpha_c obeys e' = alpha' - e/kappa - k(e) with e k(e) >= 0, so |e| decreases
    # whenever |e| > kappa max|alpha'|: after the initial transient |e| <= kappa max|alpha'|.
    # Forward Euler at dt = 1 ms adds chatter of the k term near 0 of size ~(dt c)^(1/(1-p)) ~ 1e-5
    # and an O(dt max|alpha''|) ~ 1e-2 lag, so the asserted bound carries 0.01 of slack.
    c = paper.controller.params
    k = PredefinedTimeTerm(c.theta, c.varphi, c.zeta, c.Tc)
    t = np.arange(0.0, 10.0 + DT / 2, DT)
    alpha = np.sin(t) + 0.5 * np.cos(3 * t)
    max_rate = 2.5  # |alpha'| <= 1 + 1.5
    alpha_c = np.empty_like(t)
    alpha_c[0] = alpha[0] + 1.0  # start off by 1 to see it converge (the controller starts at alpha(0))
    for i in range(len(t) - 1):
        alpha_c[i + 1] = alpha_c[i] + DT * filter_rate(k.kterm(), alpha[i], alpha_c[i], kappa)
    err = np.abs(alpha - alpha_c)
    after = t >= 1.0
    assert err[after].max() <= kappa * max_rate + 0.01
    # and it is a filter, not a copy: the lag is of the order of the bound (~0.8 of it here; a
    # filter that ignored kappa or copied alpha would fail one of the two checks)
    assert err[after].max() > 0.25 * kappa * max_rate


# --------------------------------------------------------------------------- trigger
def synthetic_outputs(n):
    t = np.arange(n) * DT
    command = np.stack([150 * np.sin(3 * t) + 30 * np.sin(17 * t), 80 * np.cos(2 * t), 40 * np.sin(5 * t) + 5], axis=1)
    v_e = np.stack([0.5 * np.sin(2 * t) + 0.1, 0.3 * np.cos(1.3 * t), 0.2 * np.sin(0.7 * t) - 0.05], axis=1)
    return t, command, v_e


def n_value(v, tau, mu, jbar, eps):
    """(48): n = -(1+mu)(v tau^2/sqrt(v^2 tau^2+eps^2) + v jbar^2/sqrt(v^2 jbar^2+eps^2))."""
    return -(1 + mu) * (
        v * tau**2 / math.sqrt(v * v * tau * tau + eps * eps) + v * jbar**2 / math.sqrt(v * v * jbar * jbar + eps * eps)
    )


@pytest.fixture(scope="module")
def trigger_run(paper):
    p = paper.trigger.params
    trig = DynamicRelativeThresholdTrigger(p, paper)
    n = 5000
    t, command, v_e = synthetic_outputs(n)
    held = np.empty((n, 3))
    fired = np.zeros((n, 3), bool)
    mu = np.empty((n, 3))
    for k in range(n):
        out = ControlOutput(tuple(command[k]), tuple(v_e[k]), (), (0.0, 0.0, 0.0))
        h, f, m = trig.update(k, t[k], out)
        held[k], fired[k], mu[k] = h, f, m
    return p, t, command, v_e, held, fired, mu


def test_trigger_holds_value_between_events(trigger_run):
    p, t, command, v_e, held, fired, mu = trigger_run
    assert fired[0].all()  # every channel transmits at t = 0
    for ch in range(3):
        quiet = ~fired[1:, ch]
        assert np.array_equal(held[1:, ch][quiet], held[:-1, ch][quiet])  # exactly held
        assert 5 < fired[:, ch].sum() < len(t) / 2  # it does fire, and it does save


def test_trigger_condition_holds_exactly_at_events(trigger_run):
    # At t_k: fire iff |n(t_k) - tau_bar| >= mu |n(t_k)| + j (51), and then tau_bar = n(t_k).
    p, t, command, v_e, held, fired, mu = trigger_run
    for ch in range(3):
        for k in range(1, len(t)):
            n = n_value(v_e[k, ch], command[k, ch], mu[k, ch], p.j_bar[ch], p.epsilon[ch])
            gap = abs(n - held[k - 1, ch]) - (mu[k, ch] * abs(n) + p.j[ch])
            if fired[k, ch]:
                assert gap >= -1e-9 * (abs(n) + 1)
                assert math.isclose(held[k, ch], n, rel_tol=1e-12, abs_tol=1e-12)
            else:
                assert gap < 1e-9 * (abs(n) + 1)


def test_inter_event_times_at_least_one_sample(trigger_run):
    _, t, _, _, _, fired, _ = trigger_run
    for ch in range(3):
        gaps = np.diff(t[fired[:, ch]])
        assert gaps.min() >= DT * (1 - 1e-9)


def test_mu_follows_its_ode(trigger_run):
    # mu' = -d_mu mu^2 (51), integrated here by solve_ivp (rtol 1e-11) against the trigger's mu(t).
    p, t, _, _, _, _, mu = trigger_run
    sol = solve_ivp(
        lambda s, m: -np.asarray(p.d_mu) * m * m, (0.0, t[-1]), list(p.mu0), t_eval=t[::250], rtol=1e-11, atol=1e-14
    )
    assert np.allclose(mu[::250], sol.y.T, rtol=1e-8)


def test_mu_solves_its_ode_for_large_decay():
    # A d_mu large enough for mu to change a lot over the interval: the trigger's mu(t) against
    # mu' = -d_mu mu^2 (51) integrated by solve_ivp (rtol 1e-12), and mu(0) = mu0.
    params = DynamicRelativeThresholdParams(mu0=(0.5, 0.2, 0.9), d_mu=(10.0, 0.0, 3.0))
    trig = DynamicRelativeThresholdTrigger(params, None)
    times = [0.0, 0.3, 2.0, 40.0]
    sol = solve_ivp(
        lambda s, m: -np.asarray(params.d_mu) * m * m,
        (0.0, 40.0),
        list(params.mu0),
        t_eval=times,
        method="DOP853",
        rtol=1e-12,
        atol=1e-15,
    )
    for i, t in enumerate(times):
        assert np.allclose(trig.mu(t), sol.y[:, i], rtol=1e-9, atol=1e-14)


# --------------------------------------------------------------------------- saturation
def test_saturation_clips_and_flags():
    for tau, lim in ((250.0, 200.0), (-250.0, 200.0), (199.9, 200.0), (200.0, 200.0), (-3.0, 1.0)):
        applied, flag = saturate(tau, lim)
        assert applied == max(-lim, min(lim, tau))
        assert flag == (abs(tau) > lim)


def test_loop_applies_saturated_held_command(repaired):
    # In the closed loop: applied = clip(held, limits) and the saturated flag is |held| > limit,
    # on a run short enough to stay cheap but long enough to saturate (the start-up saturates).
    res = simulate(repaired.with_overrides(["simulation.duration=0.5"]))
    lim = np.array(repaired.actuators.limits)
    held, applied, sat = res["held"], res["applied"], res["saturated"]
    assert np.array_equal(applied, np.clip(held, -lim, lim))
    assert np.array_equal(sat > 0.5, np.abs(held) > lim)


# --------------------------------------------------------------------------- judgment mechanism
W = PaperController.DIAGNOSTICS.index("widening")
B = PaperController.DIAGNOSTICS.index("bound")


def drive(scenario, flags, release):
    """Call the controller at a fixed state with a sequence of saturation flags."""
    sc = scenario.with_overrides([f'controller.bound.release="{release}"'])
    ctrl = PaperController(sc.controller.params, sc)
    eta, nu = sc.initial.eta, (0.4, 0.0, 0.0, 0.2, -0.3)  # non-zero velocities: v_e != 0
    rows = []
    for k, f in enumerate(flags):
        t = k * sc.simulation.dt
        out = ctrl.compute(t, eta, nu, sc.reference.sample(t), f)
        rows.append((out.diagnostics[W], out.velocity_error, out.diagnostics[B]))
    return sc.controller.params, rows


FLAGS = [(False,) * 3] * 3 + [(True, False, True)] * 5 + [(False,) * 3] * 6


@pytest.mark.parametrize("release", ["instant", "decay"])
def test_bound_widens_only_while_saturated(repaired, release):
    p, rows = drive(repaired, FLAGS, release)
    tau = p.bound.release_tau
    decay = math.exp(-repaired.simulation.dt / tau)
    prev = [0.0, 0.0, 0.0]
    for (wid, v_e, _), flags in zip(rows, FLAGS):
        for ch in range(3):
            target = p.kappa_c1[ch] * (math.exp(p.kappa_c2[ch] * abs(v_e[ch])) - 1) if flags[ch] else 0.0
            if release == "instant" or flags[ch]:
                expect = target if release == "instant" else max(target, prev[ch] * decay)
            else:
                expect = prev[ch] * decay  # decaying release: W e^{-dt/tau}
            assert math.isclose(wid[ch], expect, rel_tol=1e-12, abs_tol=1e-15), (release, ch, wid, expect)
            prev[ch] = wid[ch]
    # never widened on the channel that never saturated
    assert all(r[0][1] == 0.0 for r in rows)
    # widened while saturated (v_e != 0 here), so the check above is not vacuous
    assert all(rows[5][0][ch] > 1e-3 for ch in (0, 2))


def test_instant_release_drops_bound_at_once_decay_does_not(repaired):
    _, inst = drive(repaired, FLAGS, "instant")
    _, dec = drive(repaired, FLAGS, "decay")
    first_free = 8  # first sample after the saturated stretch
    assert inst[first_free][0][0] == 0.0
    assert dec[first_free][0][0] > 0.9 * dec[first_free - 1][0][0]
    # the bound itself is larger under decay right after release, by exactly the retained widening
    assert math.isclose(dec[first_free][2][0] - inst[first_free][2][0], dec[first_free][0][0], rel_tol=1e-9)


@pytest.mark.parametrize("every", [1, 7])
def test_periodic_trigger_transmits_every_n_samples(paper, every):
    from auv_mujoco.controllers.triggers import PeriodicParams, PeriodicTrigger

    trig = PeriodicTrigger(PeriodicParams(every=every), paper)
    _, command, v_e = synthetic_outputs(100)
    for k in range(100):
        held, fired, _ = trig.update(k, k * DT, ControlOutput(tuple(command[k]), tuple(v_e[k]), (), None))
        last = k - k % every  # the most recent transmitting sample
        assert [bool(f) for f in fired] == [k % every == 0] * 3
        assert held == tuple(command[last])


def test_trigger_output_approaches_relative_threshold_form(paper):
    # NOTES 13: away from v_e = 0, n -> -(1 + mu)(|tau| + jbar) sign(v_e); the sqrt smoothing
    # leaves a relative gap ~ eps^2 / (2 v_e^2 tau^2), < 1e-4 for |v_e tau| >= 300 with eps = 3.
    p = paper.trigger.params
    for v, tau in ((30.0, 50.0), (-25.0, -120.0), (40.0, -10.0)):
        mu0 = p.mu0[0]
        n = n_value(v, tau, mu0, p.j_bar[0], p.epsilon[0])
        limit = -(1 + mu0) * (abs(tau) + p.j_bar[0]) * math.copysign(1.0, v)
        assert math.isclose(n, limit, rel_tol=1e-4)
        out = ControlOutput((tau, 0.0, 0.0), (v, 0.0, 0.0), (), None)
        trig = DynamicRelativeThresholdTrigger(p, paper)
        held, _, mu = trig.update(0, 0.0, out)
        assert math.isclose(held[0], n_value(v, tau, mu[0], p.j_bar[0], p.epsilon[0]), rel_tol=1e-13)
