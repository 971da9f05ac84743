"""The reversing mirror of the along-track LOS (``reverse_los_band``, docs/diagnosis.md mode 19).

A vehicle that backs up to wait for p_h while its nose aims at the LOS target
ahead of it, beyond the path, moves away from the path; the mirror reflects
the cross-track part of the aim while u < 0.  Checked here: the reflection
against the geometry computed in the test, the target's rate against central
differences, the kinematic claim of the docstring on a straight path with the
heading on the aim, and, in the closed loop, a start that reverses onto p_h.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pytest
from test_never_stop import along_track_in_time, assert_target_rate_matches_central_differences

from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.controllers.guidance import AlongTrack, along_track_point, reverse_mirror
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import CONTROLLER_ALONE, load_scenario


def test_the_mirror_is_off_forwards_and_complete_beyond_the_band():
    band = 0.8
    assert reverse_mirror(0.0, band) == 1.0
    assert reverse_mirror(1.3, band) == 1.0
    assert reverse_mirror(-band / 2, band) == pytest.approx(0.0, abs=1e-15)
    assert reverse_mirror(-band, band) == pytest.approx(-1.0, abs=1e-15)
    assert reverse_mirror(-5.0, band) == -1.0
    speeds = np.linspace(-2.0, 1.0, 301)
    c = np.array([reverse_mirror(u, band) for u in speeds])
    assert np.all(np.diff(c) >= 0.0)  # monotone: the faster it backs up, the more it is mirrored
    assert np.max(np.abs(np.diff(c))) <= 2.0 * (speeds[1] - speeds[0]) / band + 1e-12  # continuous (Lipschitz)


def _perpendicular(ref, p):
    """e_perp = e - (e . t) t for e = p - p_h, computed here from the reference sample."""
    dp = np.asarray(ref.dp, float)
    t = dp / np.linalg.norm(dp)
    e = np.asarray(p, float) - np.asarray(ref.p, float)
    return e - (e @ t) * t


@pytest.mark.parametrize("c", [-1.0, -0.3, 0.0, 0.5])
def test_the_aim_is_reflected_across_the_vehicles_line_along_the_tangent(c):
    sc = load_scenario("paper")
    rng = np.random.default_rng(7)
    for _ in range(50):
        t0 = rng.uniform(0.0, 40.0)
        ref = sc.reference.sample(t0)
        eta = tuple(np.asarray(ref.p) + rng.uniform(-3.0, 3.0, 3)) + (rng.uniform(-0.5, 0.5), rng.uniform(-3, 3))
        nu = tuple(rng.uniform(-1.0, 1.0, 5))
        args = (ref, eta, nu, 0.6, 0.0, AlongTrack(2.0, 0.25, 0.5, 0.5, 1.5))
        straight = np.asarray(along_track_point(*args)[0])
        mirrored = np.asarray(along_track_point(*args, c)[0])
        cross = _perpendicular(ref, eta[:3])
        # p_t(c) - p = (a - s) t - c e_perp: the part along t is unchanged, the perpendicular part scaled by c
        np.testing.assert_allclose(mirrored, straight + (1.0 - c) * cross, atol=1e-12)
        rel_s, rel_m = straight - np.asarray(eta[:3]), mirrored - np.asarray(eta[:3])
        t = np.asarray(ref.dp) / np.linalg.norm(ref.dp)
        assert rel_m @ t == pytest.approx(rel_s @ t, abs=1e-12)
        np.testing.assert_allclose(rel_m - (rel_m @ t) * t, c * (rel_s - (rel_s @ t) * t), atol=1e-12)


@pytest.mark.parametrize("c", [-1.0, 0.0, 0.4])
@pytest.mark.parametrize("near", [False, True])
def test_the_mirrored_targets_rate_matches_finite_differences(c, near):
    ref = load_scenario("paper").reference
    eta0 = (1.6, 10.5, 10.5, 0.2, 0.7) if near else (3.0, 8.0, 12.0, 0.2, 0.7)
    nu = (-0.6, -0.2, 0.15, 0.3, -0.4)  # backing up
    h = 1e-3
    at = along_track_in_time(ref, eta0, nu, AlongTrack(2.0, 0.25, 0.5, 0.5, 1.5), c)
    assert_target_rate_matches_central_differences(at, h)


class _Straight(NamedTuple):
    p: tuple
    dp: tuple
    ddp: tuple


@pytest.mark.parametrize("c, grows", [(1.0, True), (-1.0, False)])
def test_backing_up_with_the_nose_on_the_aim(c, grows):
    """On a straight path (the x-axis, p_h at rest: s stays about constant), a vehicle backing up at
    u = -0.5 m/s with its heading kept on the aim: the offset grows with the plain aim and decays with the
    mirrored one, at about |u| / sqrt(L^2 + y^2) either way (integrated here, independent of the controller)."""
    u, L, y, x, dt = -0.5, 0.6, 0.3, 1.0, 1e-3
    for _ in range(int(2.0 / dt)):
        ref = _Straight((0.0, 0.0, 0.0), (1e-9, 0.0, 0.0), (0.0, 0.0, 0.0))  # a vanishing speed fixes t = e_x
        target = along_track_point(ref, (x, y, 0.0, 0.0, 0.0), (u, 0.0, 0.0, 0.0, 0.0), L, 0.0, AlongTrack(), c)[0]
        psi = math.atan2(target[1] - y, target[0] - x)
        x, y = x + dt * u * math.cos(psi), y + dt * u * math.sin(psi)
    if grows:
        assert y > 0.3 * math.exp(0.5 * 2.0 / math.hypot(L, 1.0))  # at least the slowest rate, |u| / rho_e(max)
    else:
        assert y < 0.3 * math.exp(-0.5 * 2.0 / math.hypot(L, 0.3))


# pt-study draw 16 (`auv-track pt-study`, seed 0), rounded: 2.6 m ahead of p_h, nearly on the path; the target
# behind the cap turns it 1 rad off the tangent, and it then backs up along that heading for 4 s.  Measured with
# the lookahead base before mode 20 (0.2 m), with which its backing-up offset is the largest of the first 5 s.
AHEAD = [
    ("initial.eta", [2.616, 9.787, 10.381, 0.086, -0.317]),
    ("disturbance.phase", 23.9),
    ("controller.guidance.lookahead", 0.2),
    ("controller.guidance.lookahead_final", 0.2),
]
AHEAD += list(CONTROLLER_ALONE)  # paper-v1's mechanism: no plan in front of it


@pytest.fixture(scope="module")
def ahead_runs():
    def run(extra):
        return simulate(load_scenario("paper", AHEAD + [("simulation.duration", 10.0)] + extra))

    return run([]), run([("controller.guidance.reverse_los_band", 1.0)])


def _cross_track(result):
    ref, p, t = result["reference"], result["eta"][:, :3], result.time
    dp = np.gradient(ref, t, axis=0)
    tangent = dp / np.linalg.norm(dp, axis=1)[:, None]
    e = p - ref
    return np.linalg.norm(e - (e * tangent).sum(1)[:, None] * tangent, axis=1)


def test_a_start_ahead_backs_up_closer_to_the_path_and_lands_sooner(ahead_runs):
    plain, mirrored = ahead_runs
    assert plain.completed and mirrored.completed
    for result in ahead_runs:
        assert np.any(result["nu"][:, 0] < -0.4)  # both back up to wait for p_h
    # measured: 1.51 m off the path at the end of the reversing without, 0.85 m with
    assert _cross_track(mirrored)[mirrored.time <= 5.0].max() < 0.7 * _cross_track(plain)[plain.time <= 5.0].max()
    distance = [np.linalg.norm(r["eta"][:, :3] - r["reference"], axis=1) for r in ahead_runs]
    settled = [r.time[np.nonzero(d > 0.1)[0][-1]] for r, d in zip(ahead_runs, distance)]
    assert settled[1] < settled[0] - 1.0  # measured 5.6 s against 7.2 s


def test_the_mirror_needs_the_along_track_guidance():
    with pytest.raises(ScenarioError, match="reverse_los_band"):
        load_scenario(
            "paper", [("controller.guidance.along_track", False), ("controller.guidance.reverse_los_band", 1.0)]
        )


def test_the_default_and_the_literal_reading_leave_it_off():
    for name in ("paper", "paper-literal"):
        assert math.isinf(load_scenario(name).controller.params.guidance.reverse_los_band)
