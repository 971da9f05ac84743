"""Turn sense with state (controller.guidance.turn_window, docs/diagnosis.md mode 14).

The branch rule is checked against hand-computed cases and against a
brute-force search over the branches written here; continuity of the
regulated error over a constructed turn; the unwrapped heading offset
against numpy's unwrap; and in closed loop, a start ahead of p_h that
turns a full loop with the option off and not with it on.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mujoco.controllers.turn_sense import heading_offset, unwrap_to, window_centre, yaw_branch
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import CONTROLLER_ALONE, load_scenario

TWO_PI = 2.0 * math.pi
W = math.pi + 1.2  # a half-width used below


def test_unwrap_to_is_the_nearest_equivalent_angle():
    rng = np.random.default_rng(3)
    for angle, previous in rng.uniform(-20.0, 20.0, (500, 2)):
        u = unwrap_to(angle, previous)
        k = (u - angle) / TWO_PI
        assert abs(k - round(k)) < 1e-9  # the same direction
        assert abs(u - previous) <= math.pi + 1e-9  # the nearest one


def test_window_centre_holds_the_final_headings_within_a_turn():
    assert window_centre(0.1, 0.15) == 0.0
    assert window_centre(-0.15, 0.15) == 0.0
    assert window_centre(0.2, 0.15) == math.pi
    assert window_centre(-3.0, 0.15) == -math.pi
    # every final heading 2 pi k that the window (half-width pi + h, h < pi) holds is within a turn of Delta(0)
    for d0 in np.linspace(-math.pi, math.pi, 41):
        c = window_centre(d0, 0.15)
        for h in (0.0, 1.2, 3.0):
            inside = [k for k in range(-3, 4) if abs(TWO_PI * k - c) <= math.pi + h]
            assert inside and all(abs(TWO_PI * k - d0) < TWO_PI for k in inside)


@pytest.mark.parametrize(
    "phi_e, offset, previous, expected",
    [
        (2.9, 0.2, 0.0, 2.9),  # goal 3.1 inside the window: the short way
        (0.3, 4.2, 0.1, 0.3 - TWO_PI),  # goal 4.5 beyond pi + 1.2: the long way, -5.98 rad
        (-2.9, -1.6, -2.8, -2.9 + TWO_PI),  # goal -4.5: the long way, +3.38 rad
        (2.75, 0.5, -3.5, 2.75 - TWO_PI),  # on a long branch: continued (-3.53, goal -3.03)
        (-3.12, 0.5, -3.16, -3.12),  # the long branch comes back through -pi: principal again
        (2.75, -1.0, -3.5, 2.75),  # continuing would take the goal to -4.53: back to the short way (1.75)
    ],
)
def test_yaw_branch_hand_cases(phi_e, offset, previous, expected):
    assert yaw_branch(phi_e, offset, previous, W) == pytest.approx(expected, abs=1e-12)


def _branch_by_search(phi_e, offset, previous, window):
    """The rule written as a search over phi_e + 2 pi n, n = -3..3."""
    candidates = [phi_e + TWO_PI * n for n in range(-3, 4)]
    if abs(previous) > math.pi:
        nearest = min(candidates, key=lambda c: abs(c - previous))
        if abs(offset + nearest) <= window:
            return nearest
    if abs(offset + phi_e) <= window:
        return phi_e
    return min(candidates, key=lambda c: abs(offset + c))


def test_yaw_branch_matches_the_search_and_keeps_the_goal_in_the_window():
    rng = np.random.default_rng(11)
    for _ in range(3000):
        phi_e = rng.uniform(-math.pi, math.pi)
        offset = rng.uniform(-W, W)
        previous = rng.uniform(-2 * math.pi, 2 * math.pi)
        r = yaw_branch(phi_e, offset, previous, W)
        assert r == pytest.approx(_branch_by_search(phi_e, offset, previous, W), abs=1e-12)
        assert abs(offset + r) <= W + 1e-12
        k = (r - phi_e) / TWO_PI
        assert abs(k - round(k)) < 1e-12  # phi_r - phi_e is a multiple of 2 pi: L_r, Phi_r unchanged


def test_regulated_error_is_continuous_over_a_long_way_turn():
    # heading 1 rad right of the path's, the target at bearing -2.5 rad (behind, to the left): the short
    # way (+2.78 rad, right) would take the heading to 3.78 > pi + 0.3, so the vehicle turns left, the
    # long way, Delta from 1 down to -2.5, in steps of 0.01 rad
    bearing, window = -2.5, math.pi + 0.3
    previous = 0.0
    raw, regulated = [], []
    for delta in np.arange(1.0, bearing, -0.01):
        phi_e = math.remainder(bearing - delta, TWO_PI)  # the LOS angle in (-pi, pi]
        previous = yaw_branch(phi_e, delta, previous, window)
        raw.append(phi_e)
        regulated.append(previous)
        assert previous == pytest.approx(bearing - delta, abs=1e-9)  # what is left of the long way
    assert np.max(np.abs(np.diff(regulated))) <= 0.01 + 1e-9
    assert np.max(np.abs(np.diff(raw))) > 6.0  # phi_e itself jumps by 2 pi halfway round


def test_heading_offset_unwraps_across_the_path_heading_wrap():
    # the path's heading turns through +-pi while psi follows it 0.3 rad behind and then overtakes
    t = np.linspace(0.0, 10.0, 2001)
    chi = 2.5 + 0.2 * t  # through pi at t ~ 3.2
    psi = chi - 0.3 + 0.1 * t
    prev = 0.0
    out = []
    for i, ti in enumerate(t):
        dp = (math.cos(chi[i]), math.sin(chi[i]), 0.1)
        prev = heading_offset(psi[i], dp, prev, i == 0)
        out.append(prev)
    np.testing.assert_allclose(out, psi - chi, atol=1e-9)


# 4 m ahead of p_h on its tangent, aligned with the path up to 0.05 rad, 2 m above it: the vehicle turns
# back and loops onto the path (a full turn) unless the window makes the second half-turn the other way.
AHEAD = [("initial.eta", [4.0, 10.0, 8.0, 0.0, 0.05]), ("simulation.duration", 20.0)]
AHEAD += list(CONTROLLER_ALONE)  # paper-v1's mechanism: no plan in front of it (the planner now plans this start)


def _excess(summary):
    return summary["net_yaw_turns"] - summary["reference_turns"]


@pytest.fixture(scope="module")
def ahead_runs():
    off = simulate(load_scenario("paper", AHEAD + [("controller.guidance.turn_window", [math.inf, math.inf])]))
    on = simulate(load_scenario("paper", AHEAD + [("controller.guidance.turn_window", [1.2, 2.1])]))
    return off.summary(), on.summary()


def test_start_ahead_loops_with_the_option_off_and_not_with_it_on(ahead_runs):
    off, on = ahead_runs
    assert off["completed"] and on["completed"]
    assert abs(_excess(off)) >= 0.95  # a full loop
    assert abs(_excess(on)) <= 0.1  # no net turn
    assert on["bound_violations"] == 0
    assert on["distance_to_reference"]["max_after_tc"] is not None


def test_turn_window_is_inactive_on_the_paper_scenario():
    off = simulate(load_scenario("paper", [("controller.guidance.turn_window", [math.inf, math.inf])]))
    on = simulate(load_scenario("paper", [("controller.guidance.turn_window", [1.2, 2.1])]))
    assert np.array_equal(off.log, on.log)
