"""Issue 10's never-stop mechanisms (margin guard, turn-first, gain floor) and the distance settling time.

Each mechanism is checked on its own definition (independent arithmetic in
the test) and in closed loop on a constructed start that stops the run with
the mechanisms off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mujoco.controllers.guidance import (
    AlongTrack,
    along_track_point,
    capture_lookahead,
    cross_track_cap,
    speed_scheduled_lookahead,
)
from auv_mujoco.controllers.performance import margin_widening
from auv_mujoco.controllers.virtual_control import (
    gain_floor,
    horizontal_bearing_cos,
    near_path_floor,
    turn_first_command,
    turn_first_weight,
)
from auv_mujoco.engine.batch import RunSet, simulate_batch
from auv_mujoco.engine.metrics import summarize
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import CONTROLLER_ALONE, load_scenario

OFF = [
    ("controller.bound.bound_margin", 1.0),
    ("controller.virtual_control.turn_first", [-math.inf, -math.inf]),
    ("controller.virtual_control.gain_floor", 0.0),
]
# The pursuit guidance of the earlier default (issue 10's runs were made with it), so that the
# never-stop mechanisms are tested alone.
PURSUIT = [
    ("controller.guidance.along_track", False),
    ("controller.guidance.lookahead", 3.0),
    ("controller.guidance.lookahead_final", 1.0),
    ("controller.guidance.lookahead_tau", 5.0),
    ("controller.guidance.lookahead_speed_gain", 0.0),
    ("controller.surge.surge_min", -math.inf),
    ("controller.virtual_control.turn_first_bearing", "body"),
]
# Facing away from the LOS target (yaw 2.66 rad, the target ~2.3 rad off the nose), 0.1 rad nose-up:
# with the mechanisms off, pitching at theta_e with L_q = cos(phi_e) < 0 drives theta_e into its bound.
BEHIND = [("initial.eta", [2.17, 14.35, 6.85, 0.1, 2.66]), ("simulation.duration", 4.0)] + PURSUIT
BEHIND += list(CONTROLLER_ALONE)  # paper-v1's mechanism: no plan in front of it


@pytest.fixture(scope="module")
def behind_runs():
    off = simulate(load_scenario("paper", BEHIND + OFF))
    on = simulate(load_scenario("paper", BEHIND))
    return off, on


def test_margin_widening_keeps_the_ratio_below_m():
    rng = np.random.default_rng(4)
    base = rng.uniform(0.1, 3.0, 200)
    w = rng.uniform(0.0, 2.0, 200)
    delta = rng.uniform(0.0, 10.0, 200)
    m = 0.6
    lifted = np.array([margin_widening(float(a), float(b), float(c), m) for a, b, c in zip(w, delta, base)])
    assert np.all(lifted >= w)  # never narrows the bound
    assert np.all(delta <= m * (base + lifted) * (1 + 1e-12))
    # where the widened bound already kept the margin, nothing changes
    keep = delta <= m * (base + w)
    assert np.array_equal(lifted[keep], w[keep])
    # the closed form max(W, |delta| / m - base), written here
    np.testing.assert_array_equal(lifted, np.maximum(w, delta / m - base))


def test_gain_floor_keeps_sign_and_magnitude():
    L = np.array([-2.0, -0.3, -0.05, -0.0, 0.0, 0.04, 0.3, 1.5])
    out = np.array([gain_floor(float(x), 0.1) for x in L])
    assert np.all(np.abs(out) >= 0.1)
    assert np.array_equal(np.sign(out[L != 0]), np.sign(L[L != 0]))
    big = np.abs(L) >= 0.1
    assert np.array_equal(out[big], L[big])
    assert gain_floor(-0.02, 0.1) == -0.1 and gain_floor(0.0, 0.1) == 0.1


def test_turn_first_weight_switches_at_the_stated_cosines():
    c_off, c_on = 0.2, 0.5
    for c in (-1.0, -0.3, 0.0, 0.2):
        assert turn_first_weight(c, c_off, c_on) == 0.0
    for c in (0.5, 0.8, 1.0):
        assert turn_first_weight(c, c_off, c_on) == 1.0
    assert turn_first_weight(0.35, c_off, c_on) == pytest.approx(0.5)
    assert turn_first_command(0.0, 7.0, 0.3) == 0.3 and turn_first_command(1.0, 7.0, 0.3) == 7.0


def test_target_behind_used_to_reach_the_bound_and_now_keeps_the_margin(behind_runs):
    off, on = behind_runs
    assert off.failure is not None and "singular" in off.failure["reason"]
    assert on.failure is None
    ratio = np.abs(on["delta"]) / on["bound"]
    assert ratio.max() <= 0.6 + 1e-9  # |delta| <= m varpi at every sample, every channel
    assert on.summary()["bound_violations"] == 0


def test_turn_first_switches_in_while_the_target_is_behind_and_out_once_ahead(behind_runs):
    _, on = behind_runs
    los = on["los"]
    cos_u = np.cos(los[:, 1]) * np.cos(los[:, 2])  # cos of the LOS angle off the nose (independent of L_u)
    cos_q = np.cos(los[:, 2])
    w = on["los_weight"]
    c_off, c_on = load_scenario("paper").controller.params.virtual_control.turn_first  # the default's cosines
    expected_u = np.clip((cos_u - c_off) / (c_on - c_off), 0.0, 1.0)
    expected_q = np.clip((cos_q - c_off) / (c_on - c_off), 0.0, 1.0)
    np.testing.assert_allclose(w[:, 0], expected_u, atol=1e-9)
    np.testing.assert_allclose(w[:, 1], expected_q, atol=1e-9)
    assert w[0, 0] == 0.0 and w[0, 1] == 0.0  # target behind at t = 0: turning first
    assert np.all(w[-500:, :2] == 1.0)  # ahead again: the paper's LOS law alone
    turning = w[:, 0] == 0.0
    # while turning, surge holds turn_speed (alpha_u = 0.3 m/s) rather than reversing at the target
    np.testing.assert_allclose(on["alpha"][turning, 0], 0.3, atol=1e-12)
    assert np.all(w[:, 2] == 1.0)  # yaw always follows its LOS law


def test_distance_settling_time_is_the_last_exceedance(behind_runs):
    _, on = behind_runs
    t = on.time
    dist = np.sqrt(((on["eta"][:, :3] - on["reference"]) ** 2).sum(axis=1))
    s = summarize(on)["distance_to_reference"]["settling_time"]
    idx = [k for k in range(len(t)) if dist[k] > 0.1]
    expected = 0.0 if not idx else (None if idx[-1] == len(t) - 1 else float(t[idx[-1]]))
    assert s == expected
    # a band larger than every distance: settled from the start
    wide = load_scenario("paper", BEHIND + [("metrics.distance_band", 100.0), ("simulation.duration", 0.5)])
    assert simulate(wide).summary()["distance_to_reference"]["settling_time"] == 0.0


def test_batch_runs_the_mechanisms_as_the_single_run_does():
    # a short horizon (numpy's SIMD kernels differ from libm by an ulp, which
    # the loop amplifies over seconds: tests/test_batch.py)
    sc = load_scenario("paper", BEHIND[:1] + [("simulation.duration", 0.15)])
    eta = np.array([sc.initial.eta, [1.5, 9.5, 9.5, 0.0, 0.0]], float)
    runs = RunSet(eta, np.zeros((2, 5)), np.array([0, 0]), np.array([0.0, 0.0]), np.array([0, 1]))
    batch = simulate_batch(sc, runs, log_every=1)
    for i in range(2):
        single = simulate(runs.member_scenario(sc, i))
        member = batch.member(i)
        assert single.log.shape == member.log.shape
        assert np.max(np.abs(single.log - member.log) / (1 + np.abs(single.log))) <= 1e-9
        a = single.summary()["distance_to_reference"]["settling_time"]
        b = batch.summaries[i]["distance_to_reference"]["settling_time"]
        assert a == b


# ---------------------------------------------------------------- along-track guidance (deliverable 2)


def _state_at(t, eta0, nu):
    """Constant body velocities from eta0: eta(t) by a fine explicit integration of Eq. (4)
    written out here (independent of auv_mujoco.core.vehicle)."""
    x, y, z, th, ps = eta0
    u, v, w, q, r = nu
    n = 2000
    h = t / n
    for _ in range(n):
        ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ps), math.sin(ps)
        x += h * (u * cp * ct - v * sp + w * cp * st)
        y += h * (u * sp * ct + v * cp + w * sp * st)
        z += h * (-u * st + w * ct)
        th += h * q
        ps += h * r / ct
    return (x, y, z, th, ps)


def along_track_in_time(ref, eta0, nu, aim, mirror=1.0, t0=3.0, L=0.6, L_rate=-0.05):
    """dt -> along_track_point(...) at t0 + dt, the vehicle moved from eta0 by Eq. (4) at the constant nu
    (:func:`_state_at`) and the lookahead L + L' dt: the samples of a central difference in time.
    ``aim``, ``mirror``: along_track_point's parameters (an AlongTrack) and cross-track sense."""

    def at(dt):
        eta = _state_at(dt, eta0, nu) if dt > 0 else eta0
        if dt < 0:
            eta = _state_at(-dt, eta0, tuple(-x for x in nu))
        return along_track_point(ref.sample(t0 + dt), eta, nu, L + L_rate * dt, L_rate, aim, mirror)

    return at


def assert_target_rate_matches_central_differences(at, h):
    """p_t' of along_track_point (the docstring's) against the central difference of p_t over +-``h`` of
    :func:`along_track_in_time`'s ``at`` (rel 1e-5, abs 1e-6 per axis); returns (at(0), at(h), at(-h))."""
    now, plus, minus = at(0.0), at(h), at(-h)
    for k in range(3):
        assert (plus[0][k] - minus[0][k]) / (2 * h) == pytest.approx(now[1][k], rel=1e-5, abs=1e-6)
    return now, plus, minus


@pytest.mark.parametrize(
    "cap, slope, capture, band",
    [
        (math.inf, 0.0, 0.0, (0.0, -1.0)),
        (math.inf, 0.4, 0.0, (0.0, -1.0)),
        (-5.0, 0.4, 0.0, (0.0, -1.0)),
        (math.inf, 0.0, 0.5, (0.0, -1.0)),
        (-5.0, 0.4, 0.5, (0.0, -1.0)),
        # held with the cap on its ramp near the path (|e_perp| ~ 0.69 m: cap_eff = 0.3 * 0.81 < s ~ 0.4 m)
        (0.3, 0.3, 0.5, (0.5, 1.5)),
    ],
)
@pytest.mark.parametrize("near", [False, True])
def test_along_track_rates_match_finite_differences(cap, slope, capture, band, near):
    sc = load_scenario("paper")
    ref = sc.reference
    # near: |e_perp| ~ 0.8 m ~ L, where the capture lookahead's exp(-|e_perp|^2 / L^2) varies most
    eta0 = (1.6, 10.5, 10.5, 0.2, 0.7) if near else (3.0, 8.0, 12.0, 0.2, 0.7)
    nu = (1.1, -0.2, 0.15, 0.3, -0.4)
    h = 1e-3
    at = along_track_in_time(ref, eta0, nu, AlongTrack(cap, slope, capture, *band))
    (_, _, _, gain0, drift0, _), plus, minus = assert_target_rate_matches_central_differences(at, h)
    s_rate_fd = (plus[2] - minus[2]) / (2 * h)
    # s' = u L_s + Phi_s
    assert s_rate_fd == pytest.approx(nu[0] * gain0 + drift0, rel=1e-5, abs=1e-7)


def _reference_heading(t):
    """The paper's reference at t, its speed |p_h'| and the yaw and pitch of its tangent."""
    ref = load_scenario("paper").reference.sample(t)
    tx, ty, tz = ref.dp
    theta = math.atan2(-tz, math.hypot(tx, ty))  # z down: a climbing tangent is a positive pitch
    return ref, math.sqrt(tx * tx + ty * ty + tz * tz), math.atan2(ty, tx), theta


def test_along_track_zero_errors_mean_on_p_h_heading_along_the_path():
    from auv_mujoco.controllers.los import los_errors

    ref, V, psi, theta = _reference_heading(7.0)
    eta = (ref.p[0], ref.p[1], ref.p[2], theta, psi)
    nu = (V, 0.0, 0.0, 0.0, 0.0)
    target, velocity, s, gain, _, _ = along_track_point(ref, eta, nu, 0.8, 0.0, AlongTrack(math.inf, 0.4))
    assert s == pytest.approx(0.0, abs=1e-12)
    assert gain == pytest.approx(1.0, abs=1e-12)  # heading along t: L_s = 1
    (rho, theta_e, phi_e), _, _ = los_errors(eta, nu, target, velocity, -1.0)
    assert rho == pytest.approx(0.8, abs=1e-12) and abs(theta_e) < 1e-12 and abs(phi_e) < 1e-12
    # off the path by 1 m sideways: rho_e = sqrt(L^2 + 1) >= L, never 0
    side = (eta[0] - math.sin(psi), eta[1] + math.cos(psi), eta[2], theta, psi)
    target, velocity, s, _, _, cross = along_track_point(ref, side, nu, 0.8, 0.0, AlongTrack(math.inf, 0.0))
    assert cross == pytest.approx(1.0, rel=1e-9)
    (rho, _, _), _, _ = los_errors(side, nu, target, velocity, -1.0)
    assert rho == pytest.approx(math.sqrt(0.8**2 + 1.0), rel=1e-9)


def test_capture_lookahead_keeps_the_los_range_ahead_of_the_pivot():
    # rho_e^2 = L^2 + |e_perp|^2 >= P^2 at every offset (exp(-x^2) >= 1 - x^2), while far from the path L
    # falls to L_min (the LOS meets the path at nearly 90 degrees) and on it L = P (the lookahead without it)
    rng = np.random.default_rng(7)
    for P, e, L_min in zip(rng.uniform(0.2, 3.5, 500), rng.uniform(0.0, 10.0, 500), rng.uniform(0.05, 1.0, 500)):
        L, _ = capture_lookahead(P, 0.0, e * e, 0.0, L_min)
        assert L * L + e * e >= P * P - 1e-12
        assert min(P, L_min) - 1e-12 <= L <= max(P, L_min) + 1e-12
    assert capture_lookahead(1.2, 0.0, 0.0, 0.0, 0.5)[0] == pytest.approx(1.2, rel=1e-14)
    assert capture_lookahead(1.2, 0.0, 6.0**2, 0.0, 0.5)[0] == pytest.approx(0.5, rel=1e-9)  # |e_perp| = 5 P
    assert capture_lookahead(0.0, 0.0, 0.0, 0.0, 0.5) == (0.5, 0.0)  # P = 0 (no lookahead): L_min, finite


@pytest.mark.parametrize("e0, e1, P0, P1", [(0.7, -1.3, 0.9, 0.2), (2.0, 0.5, 1.5, -0.4), (0.0, 0.8, 0.6, 0.0)])
def test_capture_lookahead_rate_matches_finite_differences(e0, e1, P0, P1):
    # |e_perp|(t) = e0 + e1 t and P(t) = P0 + P1 t: L'(0) from a central difference of L(t)
    def L_at(t):
        e = e0 + e1 * t
        return capture_lookahead(P0 + P1 * t, P1, e * e, e * e1, 0.3)

    h = 1e-5
    L0, rate = L_at(0.0)
    assert rate == pytest.approx((L_at(h)[0] - L_at(-h)[0]) / (2 * h), rel=1e-6, abs=1e-9)


def test_capture_lookahead_moves_the_aim_point_across_the_path_far_from_it():
    # a vehicle 4 m beside p_h with P = 4 m aims at sqrt(L_min^2 + (P^2 - L_min^2) / e) ahead of its projection
    # (the LOS crosses the path at 59 deg, not 45 deg); on the path the aim point is P ahead
    ref, V, psi, _ = _reference_heading(7.0)
    side = (ref.p[0] - 4.0 * math.sin(psi), ref.p[1] + 4.0 * math.cos(psi), ref.p[2], 0.0, psi)
    nu = (V, 0.0, 0.0, 0.0, 0.0)
    for capture, expected in ((0.0, 4.0), (0.5, math.sqrt(0.25 + 15.75 * math.exp(-1.0)))):
        target, _, s, _, _, cross = along_track_point(ref, side, nu, 4.0, 0.0, AlongTrack(math.inf, 0.0, capture))
        assert cross == pytest.approx(4.0, rel=1e-9)
        ahead = sum((target[k] - ref.p[k]) * ref.dp[k] / V for k in range(3)) - s
        assert ahead == pytest.approx(expected, rel=1e-9)
    on = (ref.p[0], ref.p[1], ref.p[2], 0.0, psi)
    target, _, s, _, _, _ = along_track_point(ref, on, nu, 1.2, 0.0, AlongTrack(math.inf, 0.0, 0.5))
    ahead = sum((target[k] - ref.p[k]) * ref.dp[k] / V for k in range(3)) - s
    assert ahead == pytest.approx(1.2, rel=1e-9)


def test_speed_scheduled_lookahead_stays_ahead_of_the_pivot_point():
    m11, d22 = 25.0, 30.0
    for u in (0.0, 0.4, 1.0, 3.0, -0.5):
        L = speed_scheduled_lookahead(0.2, 1.0, u)
        assert L == pytest.approx(0.2 + abs(u))
        assert L > m11 * abs(u) / d22  # k = 1 s > m11 / d22 = 0.83 s


def test_default_lands_on_p_h_in_the_paper_scenario():
    s = simulate(load_scenario("paper", [("simulation.duration", 12.0)])).summary()
    d = s["distance_to_reference"]
    assert s["completed"] and d["settling_time"] is not None and d["settling_time"] <= s["Tc"]
    assert d["max_after_tc"] <= 0.1


def test_horizontal_bearing_cos_is_the_heading_to_target_cosine():
    rng = np.random.default_rng(3)
    for _ in range(200):
        eta = (*rng.uniform(-5, 5, 3), rng.uniform(-1.2, 1.2), rng.uniform(-7, 7))
        target = tuple(rng.uniform(-5, 5, 3))
        bearing = math.atan2(target[1] - eta[1], target[0] - eta[0])
        assert horizontal_bearing_cos(eta, target) == pytest.approx(math.cos(bearing - eta[4]), abs=1e-12)
    assert horizontal_bearing_cos((0.0, 0.0, 0.0, 0.3, 1.0), (0.0, 0.0, -4.0)) == 1.0  # straight above


def test_over_the_top_target_is_ahead_in_the_body_frame_and_behind_horizontally():
    from auv_mujoco.controllers.los import los_errors

    # pitched up 1.1 rad, heading +x; the target 1 m behind and 3 m above (z down): outside the pitch guard
    eta = (0.0, 0.0, 0.0, 1.1, 0.0)
    target = (-1.0, 0.0, -3.0)
    (rho, theta_e, phi_e), (L_u, L_q, _), _ = los_errors(eta, (0.0,) * 5, target, (0.0, 0.0, 0.0), -1.0)
    # "ahead" for pitch (L_q = cos(phi_e) = 1) and for surge (cos of the LOS off the nose = -L_u ~ 0.70)
    assert phi_e == pytest.approx(0.0, abs=1e-12) and L_q == pytest.approx(1.0) and -L_u > 0.5
    # the target 0.79 rad above the nose (theta_e < 0 is above: z down), 1.89 rad above the forward horizontal
    assert 1.1 - theta_e == pytest.approx(math.pi - math.atan2(3.0, 1.0), abs=1e-12)
    assert horizontal_bearing_cos(eta, target) == pytest.approx(-1.0)  # behind: turn first


# Below the path by 3 m, pitched up 1.1 rad and heading back along it: the target is "over the top".
OVER_THE_TOP = [("initial.eta", [0.5, 10.0, 13.0, 1.1, 3.14159]), ("simulation.duration", 15.0)]
OVER_THE_TOP += list(CONTROLLER_ALONE)  # paper-v1's mechanism: no plan in front of it


def test_over_the_top_start_stalls_at_the_pitch_guard_with_body_cosines_and_lands_with_horizontal():
    body = simulate(load_scenario("paper", OVER_THE_TOP + [("controller.virtual_control.turn_first_bearing", "body")]))
    horizontal = simulate(
        load_scenario("paper", OVER_THE_TOP + [("controller.virtual_control.turn_first_bearing", "horizontal")])
    )
    t = body.time
    after = t >= 5.0

    def distance(r):
        return np.sqrt(((r["eta"][:, :3] - r["reference"]) ** 2).sum(axis=1))

    # body cosines: the pitch sits at the guard (1.2 rad) and the vehicle never reaches p_h
    assert np.mean(np.abs(body["eta"][after, 3]) > 1.1) > 0.9
    assert distance(body)[after].min() > 2.0
    # horizontal bearing: it levels, turns, and is within the 0.1 m band of p_h from 10 s on
    assert distance(horizontal)[t >= 10.0].max() <= 0.1
    w = horizontal["los_weight"]
    assert w[0, 0] == 0.0 and w[0, 1] == 0.0  # turning first at t = 0 (the body cosines alone say "ahead")
    assert horizontal.summary()["bound_violations"] == 0


def test_near_path_floor_ramps_from_the_floor_to_zero():
    for cross, expected in ((0.0, -0.5), (1.0, -0.5), (1.75, -0.25), (2.5, 0.0), (7.0, 0.0)):
        assert near_path_floor(-0.5, cross, 1.0, 2.5) == pytest.approx(expected, abs=1e-12)


def test_cross_track_cap_ramps_from_the_cap_to_zero():
    for cross, expected in ((0.0, 2.0), (0.5, 2.0), (1.0, 1.0), (1.5, 0.0), (4.0, 0.0)):
        assert cross_track_cap(2.0, cross, 0.0, 0.5, 1.5)[0] == pytest.approx(expected, abs=1e-12)
    # on the ramp: d cap / dt = -cap |e_perp|' / (outer - inner), |e_perp|' = (e_perp . e_perp') / |e_perp|
    assert cross_track_cap(2.0, 1.0, -0.7, 0.5, 1.5)[1] == pytest.approx(1.4, rel=1e-12)


def test_cross_track_cap_leaves_the_paper_start_waiting_and_turns_far_starts_back():
    # the paper start (1.5 m ahead of p_h, ~0.7 m off the path) is inside the inner band: bit-for-bit the same run
    base = simulate(load_scenario("paper", [("simulation.duration", 6.0)]))
    off = simulate(
        load_scenario(
            "paper", [("simulation.duration", 6.0), ("controller.guidance.along_track_cap_band", [math.inf] * 2)]
        )
    )
    np.testing.assert_array_equal(base["eta"], off["eta"])
    # a start 4 m ahead and 5 m beside the path aims behind itself (cap 0 there): the aim point's along-track
    # position is L ahead of p_h, not cap + L
    ref, V, psi, theta = _reference_heading(0.0)
    ahead = (
        ref.p[0] + 4.0 * math.cos(psi) - 5.0 * math.sin(psi),
        ref.p[1] + 4.0 * math.sin(psi) + 5.0 * math.cos(psi),
        ref.p[2],
        theta,
        psi,
    )
    nu = (0.0,) * 5
    target, _, s, _, _, cross = along_track_point(ref, ahead, nu, 0.7, 0.0, AlongTrack(2.0, 0.0, 0.0, 0.5, 1.5))
    assert cross > 1.5 and s > 2.0
    along = sum((target[k] - ref.p[k]) * ref.dp[k] / V for k in range(3))
    assert along == pytest.approx(0.7, rel=1e-9)
