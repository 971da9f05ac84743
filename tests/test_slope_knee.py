"""The slope lengthening's knee (``along_track_slope_knee``, ``along_track_slope_far``; docs/diagnosis.md, mode 21).

The lookahead is checked against its closed form (the vertical cross-track
error computed here from the geometry), bit for bit against the plain
lengthening within the knee, its rate against central differences on either
side of the knee, and in closed loop on an envelope start 5 m above the path.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_never_stop import along_track_in_time, assert_target_rate_matches_central_differences

from auv_mujoco.controllers.guidance import AlongTrack, along_track_point
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import CONTROLLER_ALONE, load_scenario

C, KNEE, FAR = 0.25, 1.0, 0.15
L0 = 0.6
NU = (1.1, -0.2, 0.15, 0.3, -0.4)


def vertical_offset(ref, eta):
    """h: the z part of e_perp = e - (e . t) t, t = p_h' / |p_h'| (written out here)."""
    p, dp = np.asarray(ref.p), np.asarray(ref.dp)
    t = dp / np.linalg.norm(dp)
    e = np.asarray(eta[:3]) - p
    return float((e - (e @ t) * t)[2])


def effective_lookahead(ref, eta, target):
    """L_eff read off the target: p_t = p_h + (s + L_eff) t with no cap."""
    p, dp = np.asarray(ref.p), np.asarray(ref.dp)
    t = dp / np.linalg.norm(dp)
    s = float((np.asarray(eta[:3]) - p) @ t)
    return float((np.asarray(target) - p) @ t) - s


@pytest.mark.parametrize("depth", [9.3, 10.6, 12.0, 15.5, 4.0])
def test_lookahead_follows_its_closed_form_on_either_side_of_the_knee(depth):
    ref = load_scenario("paper").reference.sample(3.0)
    eta = (1.6, 10.5, depth, 0.2, 0.7)
    h = vertical_offset(ref, eta)
    target = along_track_point(ref, eta, NU, L0, 0.0, AlongTrack(math.inf, C, 0.0, 0.0, -1.0, KNEE, FAR))[0]
    if abs(h) <= KNEE:
        expected = math.sqrt(L0**2 + C**2 * h**2)
    else:
        expected = math.sqrt(L0**2 + C**2 * KNEE**2 + FAR**2 * (h**2 - KNEE**2))
    assert effective_lookahead(ref, eta, target) == pytest.approx(expected, rel=1e-12)


def test_within_the_knee_the_guidance_is_the_plain_lengthening_bit_for_bit():
    sc = load_scenario("paper")
    rng = np.random.default_rng(21)
    checked = 0
    for _ in range(200):
        t = float(rng.uniform(0.0, 40.0))
        ref = sc.reference.sample(t)
        eta = tuple(float(x) for x in np.r_[np.asarray(ref.p) + rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 2)])
        nu = tuple(float(x) for x in rng.uniform(-1, 1, 5))
        if abs(vertical_offset(ref, eta)) > KNEE:
            continue
        plain = along_track_point(ref, eta, nu, L0, 0.1, AlongTrack(2.0, C, 0.5, 0.5, 1.5))
        knee = along_track_point(ref, eta, nu, L0, 0.1, AlongTrack(2.0, C, 0.5, 0.5, 1.5, KNEE, FAR), 1.0)
        assert plain == knee
        checked += 1
    assert checked > 40


@pytest.mark.parametrize("depth", [10.6, 11.2, 12.5, 14.0, 6.0])
def test_target_rate_matches_central_differences_on_either_side_of_the_knee(depth):
    ref = load_scenario("paper").reference
    eta0 = (1.6, 10.5, depth, 0.2, 0.7)
    assert abs(abs(vertical_offset(ref.sample(3.0), eta0)) - KNEE) > 0.05  # not astride the knee
    at = along_track_in_time(ref, eta0, NU, AlongTrack(math.inf, C, 0.0, 0.0, -1.0, KNEE, FAR))
    assert_target_rate_matches_central_differences(at, 1e-4)


def test_lookahead_is_continuous_across_the_knee_and_shorter_beyond_it():
    ref = load_scenario("paper").reference.sample(3.0)
    values, plain = [], []
    for depth in np.linspace(8.5, 13.5, 2001):
        eta = (1.6, 10.5, float(depth), 0.2, 0.7)
        values.append(
            effective_lookahead(
                ref,
                eta,
                along_track_point(ref, eta, NU, L0, 0.0, AlongTrack(math.inf, C, 0.0, 0.0, -1.0, KNEE, FAR))[0],
            )
        )
        plain.append(
            effective_lookahead(ref, eta, along_track_point(ref, eta, NU, L0, 0.0, AlongTrack(math.inf, C))[0])
        )
    values, plain = np.array(values), np.array(plain)
    # steps of 2.5 mm in depth: no jump larger than the plain lengthening's own slope allows (c^2 |h| / L_eff <= c)
    assert np.max(np.abs(np.diff(values))) <= C * 2.5e-3 * 1.01
    assert np.all(values <= plain + 1e-12)  # c_far < c: never longer
    assert np.max(plain - values) > 0.05  # and shorter where |h| > 1 m


# Envelope start 150 of `auv-track montecarlo --runs 1000 --seed 2026` (the draws of the acceptance tier), rounded:
# 4.9 m above the path, 0.2 m ahead of p_h, heading back along it.
ABOVE = [
    ("initial.eta", [0.463, 10.241, 5.111, -0.082, -2.878]),
    ("initial.nu", [-0.256, 0.057, -0.299, 0.030, -0.049]),
    ("disturbance.phase", 116.51),
    ("uncertainty.mode", "random"),
    ("uncertainty.delta", 0.3),
    ("simulation.seed", 744820796),
    ("simulation.duration", 20.0),
]
ABOVE += list(CONTROLLER_ALONE)  # paper-v1's mechanism: no plan in front of it


def _distance(result):
    return np.linalg.norm(result["eta"][:, :3] - result["reference"], axis=1)


def test_a_start_far_above_the_path_lands_sooner_with_the_knee():
    without = simulate(load_scenario("paper", ABOVE + [("controller.guidance.along_track_slope_knee", math.inf)]))
    with_knee = simulate(load_scenario("paper", ABOVE))
    t = with_knee.time
    late = t >= 10.0
    d_without, d_with = _distance(without), _distance(with_knee)
    # without the knee it dives at atan(1/c) at most and is still off p_h at 2 T_c; with it, it is on p_h
    assert d_without[late].max() > 0.15
    assert d_with[late].max() <= 0.1
    settle = lambda d: t[np.nonzero(d > 0.1)[0][-1]]  # noqa: E731
    assert settle(d_with) < settle(d_without) - 1.0


def test_the_paper_run_never_reaches_the_knee_and_is_the_same_run():
    base = load_scenario("paper", [("simulation.duration", 10.0)])
    off = simulate(
        load_scenario(
            "paper", [("simulation.duration", 10.0), ("controller.guidance.along_track_slope_knee", math.inf)]
        )
    )
    on = simulate(base)
    assert np.array_equal(off.log, on.log)
