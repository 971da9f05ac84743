"""The sideslip compensation of the LOS (``controllers/guidance.py``, ``sideslip_aim``; docs/remus100.md).

Checked here: the turned target against the geometry computed in the test (bearing from the vehicle
lower by k beta, range and depth unchanged), its rate against finite differences at a fixed beta (the
quasi-static reading the docstring states), the clip of beta, and, in REMUS 100's closed loop, the
claim that motivates it: without it the vehicle settles about L tan(beta) outside the helix, with it
much closer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mujoco.controllers.guidance import sideslip_aim
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import load_scenario


def _ned_velocity(eta, nu):
    """p' = R nu_lin (Eq. 4, roll 0), written here from the rotation matrix itself."""
    theta, psi = eta[3], eta[4]
    rz = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
    ry = np.array([[math.cos(theta), 0, math.sin(theta)], [0, 1, 0], [-math.sin(theta), 0, math.cos(theta)]])
    return rz @ ry @ np.asarray(nu[:3], float)


def _random_case(rng):
    eta = tuple(rng.uniform(-5.0, 5.0, 3)) + (rng.uniform(-0.4, 0.4), rng.uniform(-3.0, 3.0))
    nu = (rng.uniform(0.5, 2.0), rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2), 0.0, 0.0)
    target = tuple(np.asarray(eta[:3]) + rng.uniform(-4.0, 4.0, 3))
    velocity = tuple(rng.uniform(-2.0, 2.0, 3))
    return eta, nu, target, velocity


@pytest.mark.parametrize("gain", [0.5, 1.0])
def test_the_target_is_turned_by_minus_k_beta_about_the_vehicle(gain):
    rng = np.random.default_rng(3)
    for _ in range(50):
        eta, nu, target, velocity = _random_case(rng)
        beta = math.atan2(nu[1], nu[0])
        turned = np.asarray(sideslip_aim(eta, nu, target, velocity, gain, 1.0)[0])
        before, after = np.asarray(target) - eta[:3], turned - eta[:3]
        bearing = lambda d: math.atan2(d[1], d[0])  # noqa: E731
        turn = math.remainder(bearing(after) - bearing(before), 2 * math.pi)
        assert turn == pytest.approx(-gain * beta, abs=1e-12)
        assert math.hypot(after[0], after[1]) == pytest.approx(math.hypot(before[0], before[1]), rel=1e-12)
        assert turned[2] == target[2]


def test_off_returns_the_target_unchanged():
    eta, nu, target, velocity = _random_case(np.random.default_rng(5))
    assert sideslip_aim(eta, nu, target, velocity, 0.0, 0.3) == (target, velocity)


def test_the_turned_targets_rate_matches_finite_differences_at_fixed_beta():
    # vehicle and target both moving straight, the attitude and nu fixed (so beta is): the turned target
    # then moves as the rate returned says, to rounding (it is linear in time)
    rng = np.random.default_rng(11)
    h = 1e-3
    for _ in range(20):
        eta, nu, target, velocity = _random_case(rng)
        p_rate = _ned_velocity(eta, nu)

        def at(t, eta=eta, nu=nu, target=target, velocity=velocity, p_rate=p_rate):
            moved = tuple(np.asarray(eta[:3]) + p_rate * t) + eta[3:]
            aim = tuple(np.asarray(target) + np.asarray(velocity) * t)
            return sideslip_aim(moved, nu, aim, velocity, 1.0, 1.0)

        rate = at(0.0)[1]
        plus, minus = np.asarray(at(h)[0]), np.asarray(at(-h)[0])
        np.testing.assert_allclose((plus - minus) / (2 * h), rate, rtol=1e-7, atol=1e-8)


def test_beta_is_clipped_and_a_vehicle_not_moving_forward_gets_the_limit():
    eta, target, velocity = (0.0, 0.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    limit = 0.3
    for nu, beta in [((1.0, 5.0, 0, 0, 0), limit), ((1.0, -5.0, 0, 0, 0), -limit), ((-1.0, 0.2, 0, 0, 0), limit)]:
        turned = sideslip_aim(eta, nu, target, velocity, 1.0, limit)[0]
        assert math.atan2(turned[1], turned[0]) == pytest.approx(-beta, abs=1e-12)


def _cross_track(res):
    """The horizontal offset from the helix (m, > 0 outside the turn), from positions and reference only."""
    p, ph, t = res["eta"][:, :2], res["reference"][:, :2], res.time
    tangent = np.gradient(ph, t, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    starboard = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)  # NED: x north, y east
    return ((p - ph) * starboard).sum(axis=1)


def test_remus_settles_L_tan_beta_outside_the_helix_without_it_and_close_to_it_with_it():
    offsets = {}
    for gain in (0.0, 1.0):
        scenario = load_scenario(
            "remus100-tracking",
            [
                ("simulation.duration", 60.0),
                ("controller.guidance.sideslip_gain", gain),
                # a constant lookahead of 2 m (the model file's before its schedule), so that L tan(beta) is fixed
                ("controller.guidance.lookahead", 2.0),
                ("controller.guidance.lookahead_final", 2.0),
                ("controller.guidance.lookahead_tau", math.inf),
            ],
        )
        res = simulate(scenario)
        late = res.time >= 30.0
        nu = res["nu"][late]
        beta = float(np.mean(np.arctan2(nu[:, 1], nu[:, 0])))
        g = scenario.controller.params.guidance  # L = L(t) + k |alpha_c,u| (L(t) constant here)
        lookahead = g.lookahead + g.lookahead_speed_gain * float(np.mean(np.abs(res["alpha_c"][late, 0])))
        offsets[gain] = (float(np.mean(_cross_track(res)[late])), lookahead * math.tan(beta))
    off, expected = offsets[0.0]
    assert expected > 0.15  # the helix makes REMUS slip outward noticeably
    assert off == pytest.approx(expected, rel=0.2)
    assert abs(offsets[1.0][0]) < 0.25 * off
