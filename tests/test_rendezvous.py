"""The rendezvous floor on alpha_u (issue 10, docs/diagnosis.md mode 15).

The speed |p_h'| rho_e / a is checked against its meaning (a vehicle moving
straight at it reaches the LOS target when p_h does: the meeting time found
by bisection, independently of the formula), the relative motion it gives
(central differences), the blend with the waiting floor, the feasible-climb
weight against its closed form, and in closed loop on an envelope start that
reverses after T_c with the option off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mujoco.controllers.guidance import reference_lead
from auv_mujoco.controllers.virtual_control import feasible_climb_weight, rendezvous_floor
from auv_mujoco.core.reference import ReferenceSample
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import CONTROLLER_ALONE, load_scenario
from auv_mujoco.studies.montecarlo import draw_runs, parse_draws

BIG = 1e9  # no alpha limit in the geometric tests


def _unit(v):
    return v / np.linalg.norm(v)


def _geometry(rng):
    """A straight path through p0 with unit tangent t, p_h(tau) = p0 + V tau t, a target a ahead of p0
    on it and a vehicle ahead of p_h (s > 0) off the path (d in the normal plane)."""
    t = _unit(rng.normal(size=3))
    n = _unit(np.cross(t, rng.normal(size=3)))
    p0 = rng.uniform(-5, 5, size=3)
    V = rng.uniform(0.2, 1.0)
    s = rng.uniform(0.05, 3.0)
    d = rng.uniform(0.1, 6.0)
    a = rng.uniform(s * 0.2, s + 3.0)  # the target may lie behind the vehicle's projection (a < s) or ahead
    return t, p0, V, p0 + s * t + d * n, p0 + a * t, a


def _rendezvous_speed(V, p, target, a):
    # near = 0, weight 1, s beyond the scale: the floor is the rendezvous speed itself
    return rendezvous_floor(-0.5, 1.0, 1.0, 0.0, 1.0, V, float(np.linalg.norm(target - p)), a, BIG)


def test_vehicle_at_the_rendezvous_speed_reaches_the_target_when_p_h_does():
    rng = np.random.default_rng(15)
    for _ in range(200):
        t, p0, V, p, target, a = _geometry(rng)
        u = _rendezvous_speed(V, p, target, a)
        direction = _unit(target - p)

        # when does p_h reach the target? bisection on its along-track position (p_h(tau) - target) . t
        lo, hi = 0.0, 1.0
        while (p0 + V * hi * t - target) @ t < 0.0:
            hi *= 2.0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if (p0 + V * mid * t - target) @ t < 0.0 else (lo, mid)
        meeting = 0.5 * (lo + hi)
        vehicle = p + u * meeting * direction
        scale = 1.0 + np.linalg.norm(target - p)
        assert np.linalg.norm(vehicle - target) <= 1e-9 * scale
        assert np.linalg.norm(vehicle - (p0 + V * meeting * t)) <= 1e-9 * scale


def test_along_track_and_cross_track_errors_decay_at_the_same_rate():
    # in the frame of p_h the vehicle moves straight at p_h: d/dtau (p - p_h) = -(V / a) (p - p_h)
    rng = np.random.default_rng(7)
    h = 1e-5
    for _ in range(100):
        t, p0, V, p, target, a = _geometry(rng)
        u = _rendezvous_speed(V, p, target, a)
        direction = _unit(target - p)

        def error(tau):
            return (p + u * tau * direction) - (p0 + V * tau * t)

        rate = (error(h) - error(-h)) / (2 * h)
        np.testing.assert_allclose(rate, -(V / a) * (p - p0), rtol=1e-6, atol=1e-8)


def test_rendezvous_floor_blends_with_the_waiting_floor():
    lower, V, rho, a, limit = -0.4, 0.5, 3.0, 1.2, 3.0
    u = V * rho / a  # 1.25 m/s, below the limit
    # near the path (ramp 1) and behind p_h (s <= 0): the waiting floor, to the last bit
    assert rendezvous_floor(lower, 0.7, 1.0, 1.0, 1.0, V, rho, a, limit) == lower
    assert rendezvous_floor(lower, 0.0, 1.0, 0.0, 1.0, V, rho, a, limit) == lower
    assert rendezvous_floor(lower, -2.0, 1.0, 0.3, 1.0, V, rho, a, limit) == lower
    # on the ramp, with the turn-first weight and the along-track ramp clip(s / scale, 0, 1)
    near, w, s, scale = 0.25, 0.5, 0.3, 0.6
    expected = near * lower + (1 - near) * w * (s / scale) * u
    assert rendezvous_floor(lower, s, scale, near, w, V, rho, a, limit) == pytest.approx(expected, rel=1e-12)
    # the alpha limit caps the speed
    assert rendezvous_floor(lower, 2.0, 1.0, 0.0, 1.0, V, 30.0, a, limit) == pytest.approx(limit, rel=1e-12)
    # turning first (w = 0): no forward push beyond the ramped waiting floor
    assert rendezvous_floor(lower, 2.0, 1.0, 0.4, 0.0, V, rho, a, limit) == pytest.approx(0.4 * lower, rel=1e-12)


def test_feasible_climb_weight_against_the_elevation():
    limit = 1.2
    eta = (1.0, -2.0, 3.0, 0.0, 0.4)
    for chi, expected in (
        (0.0, 1.0),
        (0.9, 1.0),
        (limit - 0.2, 1.0),
        (limit - 0.1, (math.cos(limit - 0.1) - math.cos(limit)) / (math.cos(limit - 0.2) - math.cos(limit))),
        (limit, 0.0),
        (1.5, 0.0),
    ):
        for sign in (1.0, -1.0):  # above (z down: negative dz) and below
            r, az = 2.5, 0.7
            target = (
                eta[0] + r * math.cos(chi) * math.cos(az),
                eta[1] + r * math.cos(chi) * math.sin(az),
                eta[2] - sign * r * math.sin(chi),
            )
            assert feasible_climb_weight(eta, target, limit) == pytest.approx(expected, abs=1e-9)


def test_reference_lead_is_the_along_track_distance_ahead_of_p_h():
    ref = ReferenceSample((1.0, 2.0, 3.0), (0.3, -0.4, 0.0), (0.0, 0.0, 0.0))
    t = np.array([0.6, -0.8, 0.0])
    normal = np.array([0.0, 0.0, 1.0])
    target = tuple(np.array(ref.p) + 1.7 * t + 2.2 * normal)
    speed, lead = reference_lead(ref, target)
    assert speed == pytest.approx(0.5, rel=1e-12)
    assert lead == pytest.approx(1.7, rel=1e-12)


# Run 80 of the seed-7 envelope (the montecarlo draws of docs/diagnosis.md mode 12: positions +-5 m, yaw +-pi, pitch +-0.3, velocities +-0.3, random
# phase, Delta ~ U[0, 0.3], 20 s): 2.7 m ahead of p_h and 5.3 m below the path. With the option off it climbs
# at the pitch guard and, still ahead of p_h and several metres below the path after T_c, backs off at the
# waiting floor, away from the path, for 11 % of the time after T_c.
ENVELOPE = [
    ("uncertainty.mode", "random"),
    ("uncertainty.delta", 0.3),
    ("simulation.duration", 20.0),
]
ENVELOPE += list(CONTROLLER_ALONE)  # paper-v1's mechanism: no plan in front of it
DRAWS = ["position=5", "yaw=3.14159", "pitch=0.3", "velocity=0.3", "phase=1000"]


def _envelope_run(index, overrides):
    # without the turn window (mode 14), reverse_ramp (mode 16), surge's kappa (mode 17) and the turn-first cosines
    # of mode 18, the slope knee of mode 21 and the loop guards of mode 22, which came after the rendezvous floor and
    # change this start's approach and reversing by themselves
    off = [
        ("controller.guidance.along_track_slope_knee", math.inf),
        ("controller.guidance.turn_window_release", 0.0),
        ("controller.virtual_control.gain_damping", [0.0, 0.0, 0.0]),
        ("controller.surge.reverse_ramp", math.inf),
        ("controller.guidance.turn_window", [math.inf, math.inf]),
        ("controller.kappa_filter", [0.1, 0.1, 0.1]),
        ("controller.virtual_control.turn_first", [0.2, 0.5]),
    ]
    sc = load_scenario("paper", ENVELOPE + off + overrides)
    runs = draw_runs(sc, 1, parse_draws(DRAWS), seed=7, start=index)
    return simulate(runs.member_scenario(sc, 0))


def test_rendezvous_floor_stops_the_envelope_start_from_reversing_after_tc():
    off = _envelope_run(80, [])
    on = _envelope_run(80, [("controller.surge.surge_rendezvous_band", [0.5, 1.5])])
    s_off, s_on = off.summary(), on.summary()
    assert s_off["reverse_fraction_after_tc"] > 0.05
    assert s_on["reverse_fraction_after_tc"] <= 0.01
    for r in (off, on):
        assert r.summary()["bound_violations"] == 0

    def distance(r):
        return np.sqrt(((r["eta"][:, :3] - r["reference"]) ** 2).sum(axis=1))

    # it closes on the path instead: more than 1 m nearer to p_h at T_c (it does not land sooner: mode 15)
    at_tc = np.searchsorted(off.time, 5.0)
    assert distance(on)[at_tc] < distance(off)[at_tc] - 1.0


def test_rendezvous_off_is_the_default_and_the_paper_run_is_unchanged_inside_the_band():
    base = simulate(load_scenario("paper", [("simulation.duration", 6.0)]))
    # the paper start (1.5 m ahead of p_h, ~0.7 m off the path) stays within 1 m of it: ramp 1, the same run
    on = simulate(
        load_scenario("paper", [("simulation.duration", 6.0), ("controller.surge.surge_rendezvous_band", [1.0, 2.0])])
    )
    np.testing.assert_array_equal(base["eta"], on["eta"])


def test_rendezvous_band_needs_the_along_track_floor():
    from auv_mujoco.base.errors import ScenarioError

    with pytest.raises(ScenarioError, match="surge_rendezvous_band"):
        load_scenario(
            "paper",
            [("controller.surge.surge_rendezvous_band", [0.5, 1.5]), ("controller.surge.surge_min_scale", math.inf)],
        )
    with pytest.raises(ScenarioError, match="surge_rendezvous_band"):
        load_scenario("paper", [("controller.surge.surge_rendezvous_band", [1.5, 0.5])])


def test_engines_agree_with_the_rendezvous_floor_active():
    # the first second of the envelope start above: 5.3 m off the path and ahead of p_h, the floor acts
    sc = load_scenario(
        "paper", ENVELOPE + [("simulation.duration", 1.0), ("controller.surge.surge_rendezvous_band", [0.5, 1.5])]
    )
    member = draw_runs(sc, 1, parse_draws(DRAWS), seed=7, start=80).member_scenario(sc, 0)
    compiled = simulate(member, engine="compiled")
    python = simulate(member, engine="python")
    assert np.max(np.abs(compiled.log - python.log) / (1.0 + np.abs(python.log))) <= 1e-9
