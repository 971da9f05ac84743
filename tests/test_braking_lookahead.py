"""The braking-curve lookahead of the along-track LOS (``approach_curvature``; docs/remus100.md).

Beyond k L^2 of the path the lookahead is lengthened so that the LOS meets
the path at tan(chi) = sqrt(2 k x - k^2 L^2), k the curvature left to turn
back with on the vehicle's side of the turn.  Checked here: the lookahead
against that closed form, with the cross-track distance and the path's
curvature computed in the test from the reference's samples (the curvature
by a central difference of the tangent along the arc); the plain aim bit for
bit within k L^2 and with kappa = 0; continuity of L_eff and of its slope
across k L^2; the target's rate against central differences; and in the
closed loop, on REMUS 100 from a start outside the helix's turn, an earlier
capture than the time-shrinking lookahead alone gives.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_never_stop import along_track_in_time, assert_target_rate_matches_central_differences

from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.controllers.guidance import AlongTrack, along_track_point
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import load_scenario

KAPPA = 0.02  # 1/m
LEAST = 0.004  # 1/m: the least k (inside the helix's turn, kappa - 1/R < 0, this is k)
L0 = 0.6  # m
NU = (1.4, 0.1, 0.02, 0.01, -0.05)
T0 = 3.0


def aim(kappa=KAPPA):
    """No cap, no slope or capture lookahead: the braking curve alone."""
    return AlongTrack(math.inf, 0.0, 0.0, 0.0, -1.0, math.inf, 0.0, kappa, LEAST)


def helix():
    return load_scenario("remus100-tracking").reference


def geometry(ref, t, p):
    """(t, e_perp, the curvature vector dt/ds) at p, from the reference's samples (written out here)."""
    h = 1e-4
    tangents = []
    for dt in (-h, 0.0, h):
        dp = np.asarray(ref.sample(t + dt).dp, float)
        tangents.append(dp / np.linalg.norm(dp))
    sample = ref.sample(t)
    speed = np.linalg.norm(np.asarray(sample.dp, float))
    curvature = (tangents[2] - tangents[0]) / (2 * h * speed)
    e = np.asarray(p, float) - np.asarray(sample.p, float)
    return tangents[1], e - (e @ tangents[1]) * tangents[1], curvature


def effective_lookahead(ref, t, eta, target):
    """L_eff read off the target: p_t = p_h + (s + L_eff) t with no cap."""
    tangent, _, _ = geometry(ref, t, eta[:3])
    e = np.asarray(eta[:3], float) - np.asarray(ref.sample(t).p, float)
    return float((np.asarray(target) - np.asarray(ref.sample(t).p)) @ tangent) - float(e @ tangent)


def start_off_the_path(ref, t, offset, sideways):
    """eta at ``offset`` m across the path, towards the centre of its turn for sideways = +1."""
    tangent, _, curvature = geometry(ref, t, ref.sample(t).p)
    n = curvature[:2] / np.linalg.norm(curvature[:2])
    p = np.asarray(ref.sample(t).p, float) + sideways * offset * np.r_[n, 0.0]
    return (float(p[0]), float(p[1]), float(p[2]), 0.0, math.atan2(tangent[1], tangent[0]))


@pytest.mark.parametrize("sideways", [1.0, -1.0])
@pytest.mark.parametrize("offset", [0.001, 0.004, 0.02, 0.3, 1.5, 6.0])
def test_lookahead_follows_the_braking_curve_on_either_side_of_the_turn(offset, sideways):
    ref = helix()
    eta = start_off_the_path(ref, T0, offset, sideways)
    _, cross, curvature = geometry(ref, T0, eta[:3])
    x = float(np.hypot(cross[0], cross[1]))
    k = max(KAPPA - float(cross[:2] @ curvature[:2]) / x, LEAST)
    target = along_track_point(ref.sample(T0), eta, NU, L0, 0.0, aim())[0]
    L = effective_lookahead(ref, T0, eta, target)
    if x <= k * L0**2:
        assert L == pytest.approx(L0, rel=1e-9)
    else:
        # the LOS meets the path on the braking curve: tan(chi) = x / L_eff = sqrt(2 k x - k^2 L^2)
        assert x / L == pytest.approx(math.sqrt(2 * k * x - k * k * L0 * L0), rel=1e-6)
        assert L > L0


def test_inside_the_turn_the_approach_is_shallower_than_outside_it():
    ref = helix()
    for offset in (0.1, 0.5, 2.0):
        looks = []
        for sideways in (1.0, -1.0):
            eta = start_off_the_path(ref, T0, offset, sideways)
            looks.append(
                effective_lookahead(ref, T0, eta, along_track_point(ref.sample(T0), eta, NU, L0, 0.0, aim())[0])
            )
        # inside, turning back needs a tighter turn than the path's (k = kappa - 1/R), outside an easier one
        assert looks[0] > looks[1]


def test_off_or_within_k_L2_of_the_path_the_aim_is_the_plain_one_bit_for_bit():
    ref = helix()
    rng = np.random.default_rng(29)
    near = 0
    for _ in range(200):
        t = float(rng.uniform(0.0, 60.0))
        sample = ref.sample(t)
        eta = tuple(float(v) for v in np.r_[np.asarray(sample.p) + rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 2)])
        nu = tuple(float(v) for v in rng.uniform(-1, 1, 5))
        plain = AlongTrack(2.0, 0.25, 0.5, 0.5, 1.5, 2.0, 0.15)
        assert along_track_point(sample, eta, nu, L0, 0.1, plain) == along_track_point(
            sample, eta, nu, L0, 0.1, plain._replace(approach_curvature=0.0)
        )
        _, cross, _ = geometry(ref, t, eta[:3])
        if np.hypot(cross[0], cross[1]) < LEAST * L0**2:  # k >= LEAST: within k L^2 on either side
            braking = plain._replace(approach_curvature=KAPPA, approach_curvature_min=LEAST)
            lengthened = along_track_point(sample, eta, nu, L0, 0.1, braking)
            assert lengthened == along_track_point(sample, eta, nu, L0, 0.1, plain)
            near += 1
    rng2 = np.random.default_rng(30)
    for _ in range(50):  # near the path on purpose
        t = float(rng2.uniform(0.0, 60.0))
        eta = start_off_the_path(ref, t, float(rng2.uniform(0.0, 0.99 * LEAST * L0**2)), float(rng2.choice([-1, 1])))
        plain = AlongTrack(math.inf)
        assert along_track_point(ref.sample(t), eta, NU, L0, 0.1, aim()) == (
            along_track_point(ref.sample(t), eta, NU, L0, 0.1, plain)
        )


def test_lookahead_and_its_slope_are_continuous_across_k_L2():
    ref = helix()

    def look(x):
        eta = start_off_the_path(ref, T0, float(x), -1.0)
        return effective_lookahead(ref, T0, eta, along_track_point(ref.sample(T0), eta, NU, L0, 0.0, aim())[0])

    # outside the turn: k = kappa + |dt/ds| (the helix's horizontal curvature, about 1/30 m), from x0 = k L0^2
    _, _, curvature = geometry(ref, T0, ref.sample(T0).p)
    x0 = (KAPPA + float(np.hypot(curvature[0], curvature[1]))) * L0**2
    looks = np.array([look(x) for x in np.linspace(0.2, 2.0, 1801) * x0])
    assert np.all(looks >= L0 - 1e-9)
    assert np.max(np.abs(np.diff(looks))) < 1e-3 * L0  # no jump
    # no kink: the slope just beyond x0 is as flat as within it (0), while further out it lengthens
    h = 1e-6 * x0
    assert abs(look(x0 + 2 * h) - look(x0 + h)) / h < 1e-3
    assert abs(look(x0 - h) - look(x0 - 2 * h)) / h < 1e-6  # (L read off the target: rounding)
    assert (look(2 * x0 + h) - look(2 * x0)) / h > 0.05


@pytest.mark.parametrize("sideways, offset", [(1.0, 0.5), (-1.0, 0.5), (-1.0, 3.0)])
def test_target_rate_matches_central_differences(sideways, offset):
    ref = helix()
    eta0 = start_off_the_path(ref, T0, offset, sideways)
    at = along_track_in_time(ref, eta0, NU, aim(), t0=T0)
    assert_target_rate_matches_central_differences(at, 1e-4)


def test_remus_outside_the_turn_reaches_the_helix_sooner_than_with_the_shrinking_lookahead_alone():
    """A start 0.6 m outside the helix, along its tangent: the time-shrinking lookahead alone (L(0) = 13.1 m,
    tau = 9.714 s, the schedule shipped before the braking curve) approaches at tan(chi) = x / L(t) and creeps
    in; the braking curve approaches as steeply as the turn back allows. Both runs: the shipped scenario
    otherwise, 30 s, analytic plant (measured when written: within 0.1 m of the circle from 11.6 s against
    14.7 s, mean distance 0.211 against 0.247 m)."""
    base = [("simulation.duration", 30.0), ("plant.name", "ode"), ("current.speed", 0.0)]
    sc = load_scenario("remus100-tracking", base)
    assert sc.controller.params.guidance.approach_curvature > 0.0  # the shipped default uses it
    eta = start_off_the_path(sc.reference, 0.0, 0.6, -1.0)
    start = [("initial.eta", list(eta))]
    old = [
        ("controller.guidance.approach_curvature", 0.0),
        ("controller.guidance.lookahead", 13.1),
        ("controller.guidance.lookahead_tau", 9.714),
    ]
    arrive, mean = [], []
    for extra in ([], old):
        res = simulate(load_scenario("remus100-tracking", base + start + extra))
        assert res.summary()["completed"]
        x, y = res["eta"][:, 0], res["eta"][:, 1] + 30.0
        e = np.hypot(x, y) - 30.0
        off = np.flatnonzero(np.abs(e) > 0.1)
        arrive.append(res.time[off[-1] + 1])
        mean.append(float(np.linalg.norm(res["eta"][:, :3] - res["reference"], axis=1).mean()))
    assert arrive[0] < arrive[1] - 2.0  # within 0.1 m of the circle for good at least 2 s sooner
    assert mean[0] < 0.9 * mean[1]


def test_the_ipopt_planner_refuses_the_braking_curve():
    with pytest.raises(ScenarioError) as err:
        load_scenario(
            "paper",
            [("capture.planner", "compiled+ipopt"), ("controller.guidance.approach_curvature", 0.02)],
        )
    assert err.value.field == "capture.planner"
    assert "approach_curvature" in str(err.value)
