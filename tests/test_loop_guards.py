"""Mode 22 (issue 10): the branch release of the turn sense and the damped yaw gain.

Each mechanism is checked against the rule written out here (a search over the
branches, the damped inverse's closed form), and in closed loop on the two
envelope starts that made them: starts that loop at T_c, with the yaw at its
rate limit, and reverse after T_c for more than 1 % of the time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_rendezvous import DRAWS

from auv_mujoco.controllers.predefined_time import PredefinedTimeTerm
from auv_mujoco.controllers.turn_sense import yaw_branch
from auv_mujoco.controllers.virtual_control import damped_gain, virtual_control
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import CONTROLLER_ALONE, load_scenario
from auv_mujoco.studies import montecarlo as mc

TWO_PI = 2.0 * math.pi
W = math.pi + 2.1  # the default window's half-width about c = +-pi
RELEASE = 0.5 * math.pi


def _branch_by_search(phi_e, offset, previous, window, release):
    """The rule with the release, written as a search over phi_e + 2 pi n, n = -3..3."""
    candidates = [phi_e + TWO_PI * n for n in range(-3, 4)]
    short_inside = abs(offset + phi_e) <= window
    if abs(previous) > math.pi:
        nearest = min(candidates, key=lambda c: abs(c - previous))
        released = abs(phi_e) < release and abs(offset + phi_e) <= math.pi
        if abs(offset + nearest) <= window and not released:
            return nearest
    if short_inside:
        return phi_e
    return min(candidates, key=lambda c: abs(offset + c))


def test_a_long_branch_to_a_target_ahead_is_released_to_the_short_way():
    # start 971 of seed 4242 at 3.2 s: the goal unwrapped to 2 pi - 0.07 while the target is 0.07 rad off the nose
    offset, phi_e, previous = -2.95, -0.07, TWO_PI - 0.08
    assert yaw_branch(phi_e, offset, previous, W) == pytest.approx(phi_e + TWO_PI, abs=1e-12)  # off: a full loop
    assert yaw_branch(phi_e, offset, previous, W, RELEASE) == pytest.approx(phi_e, abs=1e-12)


@pytest.mark.parametrize(
    "phi_e, offset, previous",
    [
        (2.0, -0.5, 2.0 - TWO_PI),  # the target 2 rad off the nose, beyond R: continued (goal -4.78)
        (-0.3, -3.3, TWO_PI - 0.3),  # the short way's goal -3.6 is beyond pi of the centre: continued (goal 2.68)
    ],
)
def test_no_release_beyond_the_nose_band_or_near_the_windows_edge(phi_e, offset, previous):
    continued = previous  # phi_e + 2 pi n nearest to previous is previous itself here
    assert yaw_branch(phi_e, offset, previous, W) == pytest.approx(continued, abs=1e-12)
    assert yaw_branch(phi_e, offset, previous, W, RELEASE) == pytest.approx(continued, abs=1e-12)


def test_branch_with_release_matches_the_search_and_keeps_the_goal_in_the_window():
    rng = np.random.default_rng(22)
    released = 0
    for _ in range(5000):
        phi_e = rng.uniform(-math.pi, math.pi)
        offset = rng.uniform(-W, W)
        previous = rng.uniform(-2 * math.pi, 2 * math.pi)
        r = yaw_branch(phi_e, offset, previous, W, RELEASE)
        assert r == pytest.approx(_branch_by_search(phi_e, offset, previous, W, RELEASE), abs=1e-12)
        assert abs(offset + r) <= W + 1e-12
        k = (r - phi_e) / TWO_PI
        assert abs(k - round(k)) < 1e-12
        released += r != yaw_branch(phi_e, offset, previous, W)
    assert released > 100  # the draws do reach the release


def test_release_does_not_chatter_as_the_bearing_swings_round():
    # the target's bearing sweeps +-(pi/2 - 0.05) about the nose, the heading fixed well inside the window: once
    # released the branch stays principal; off, it stays on the long branch (regulated error ~ 2 pi)
    offset = -2.95
    for release, expected_min in ((RELEASE, 0.0), (0.0, math.pi)):
        previous = TWO_PI - 0.1
        values = []
        for phi_e in (math.pi / 2 - 0.05) * np.sin(np.linspace(0.0, 6 * math.pi, 600)) - 0.1:
            previous = yaw_branch(phi_e, offset, previous, W, release)
            values.append(previous)
        later = np.abs(values[1:])
        assert (later.max() < math.pi) if release else (later.min() > expected_min)


def test_damped_gain_is_the_damped_inverse_below_the_band_and_l_above():
    a = 0.3
    for L in np.concatenate([np.linspace(-1.5, -0.1, 57), np.linspace(0.1, 1.5, 57)]):
        got = damped_gain(L, a)
        # closed form of the gain (36) divides by
        expected = L if abs(L) >= a else a * a / L
        assert got == pytest.approx(expected, rel=1e-15)
        assert math.copysign(1.0, got) == math.copysign(1.0, L)  # the sign of L_v, as the floor keeps it
        assert abs(1.0 / got) <= 1.0 / a + 1e-12  # the inverse never exceeds 1/a: alpha is bounded by the band
    # continuous at |L| = a from either side, and the inverse goes to 0 with L
    eps = 1e-9
    assert damped_gain(a - eps, a) == pytest.approx(damped_gain(a + eps, a), rel=1e-7)
    assert 1.0 / damped_gain(1e-6, a) == pytest.approx(1e-6 / a**2, rel=1e-12)
    assert damped_gain(0.0, a) == 0.0  # an unfloored 0 is left for the run to stop on


def test_damped_virtual_control_shrinks_with_l_instead_of_growing():
    kt = PredefinedTimeTerm(Tc=5.0, theta=0.9, varphi=0.65, zeta=1.0).kterm()

    def alpha(L):  # delta, bound, bound_rate, xi, gamma, s, L, Phi, ell, limit
        return virtual_control(kt, 0.4, 1.0, -0.2, 0.5, 1.5, 0.8, L, 0.3, 2.0, 1e9)

    small = [alpha(damped_gain(L, 0.3)) for L in (0.29, 0.2, 0.1, 0.05)]
    plain = [alpha(L) for L in (0.29, 0.2, 0.1, 0.05)]
    assert np.all(np.abs(np.diff(small)) > 0) and np.all(np.diff(np.abs(small)) < 0)  # shrinks with L
    assert np.all(np.diff(np.abs(plain)) > 0)  # the plain inverse grows
    # the damped one is the plain one at L = a^2 / L (an independent evaluation of the same expression)
    assert small[2] == pytest.approx(alpha(0.09 / 0.1), rel=1e-12)


# The two looping starts of `auv-track montecarlo --runs 1000 --seed S --draw position=5 --draw yaw=3.14159
# --draw pitch=0.3 --draw velocity=0.3 --draw phase=1000` (the commands of docs/diagnosis.md, mode 22), drawn
# exactly as the study draws them (DRAWS: test_rendezvous's, the same envelope draws).
ENVELOPE = [("uncertainty.mode", "random"), ("uncertainty.delta", 0.3), ("simulation.duration", 12.0)]
ENVELOPE += list(CONTROLLER_ALONE)  # paper-v1's mechanism: no plan in front of it
MODE_22_OFF = [
    ("controller.guidance.turn_window_release", 0.0),
    ("controller.virtual_control.gain_damping", [0.0, 0.0, 0.0]),
]


def _envelope_run(seed, index, overrides=()):
    scenario = load_scenario("paper", ENVELOPE + list(overrides))
    runs = mc.draw_runs(scenario, 1, mc.parse_draws(DRAWS), seed, start=index)
    return simulate(runs.member_scenario(scenario, 0))


def _reversing_after_tc(result, tc=5.0):
    after = result.time >= tc
    return float(np.mean(result["nu"][after, 0] < 0.0))


def _yaw_travel(result):
    return float(np.abs(np.diff(result["eta"][:, 4])).sum())


@pytest.mark.parametrize("seed, index", [(4242, 971), (777, 501)])
def test_the_looping_starts_no_longer_reverse_after_tc(seed, index):
    before = _envelope_run(seed, index, MODE_22_OFF)
    now = _envelope_run(seed, index)
    assert before.completed and now.completed
    assert _reversing_after_tc(before) > 0.01  # the limit, broken without mode 22
    assert _reversing_after_tc(now) <= 0.01
    assert _yaw_travel(now) < _yaw_travel(before) - 2.0  # and the loop is gone: at least 2 rad less yaw turned


def test_the_paper_run_never_uses_either_and_is_the_same_run():
    short = [("simulation.duration", 10.0)]
    off = simulate(load_scenario("paper", short + MODE_22_OFF))
    on = simulate(load_scenario("paper", short))
    assert np.array_equal(off.log, on.log)
