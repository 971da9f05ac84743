"""Reversing only during the capture (``reverse_ramp``, ``surge_creep``; docs/diagnosis.md, mode 16).

The floor is checked against its definition written out here, and in closed
loop on an envelope start that reverses after T_c with the option off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mujoco.controllers.virtual_control import capture_floor
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import CONTROLLER_ALONE, load_scenario

TC, RAMP, CREEP = 5.0, 1.0, 0.2


def expected_floor(lower, t):
    """The definition: lower before T_c - ramp, max(lower, creep) from T_c on, linear in t between."""
    held = max(lower, CREEP)
    if t <= TC - RAMP:
        return lower
    if t >= TC:
        return held
    share = (t - (TC - RAMP)) / RAMP
    return (1.0 - share) * lower + share * held


@pytest.mark.parametrize("lower", [-0.5, -0.13, 0.0, 0.15, 0.2, 1.7])
def test_floor_follows_its_definition(lower):
    for t in np.linspace(0.0, 8.0, 801):
        assert capture_floor(lower, float(t), TC, RAMP, CREEP) == pytest.approx(
            expected_floor(lower, float(t)), abs=1e-12
        )
    # untouched before the ramp (bit for bit: the paper run's capture is unchanged), held after T_c
    assert capture_floor(lower, TC - RAMP - 1e-9, TC, RAMP, CREEP) == lower
    assert capture_floor(lower, TC, TC, RAMP, CREEP) == max(lower, CREEP)


def test_floor_is_continuous_and_rises_monotonically_through_the_ramp():
    times = np.linspace(TC - RAMP - 0.1, TC + 0.1, 12001)  # steps of 0.1 ms
    values = np.array([capture_floor(-0.5, float(t), TC, RAMP, CREEP) for t in times])
    assert np.all(np.diff(values) >= 0.0)
    # the largest step is the slope (0.7 m/s per s) times the step, nothing jumps
    assert np.max(np.diff(values)) == pytest.approx(0.7 * (times[1] - times[0]), rel=1e-6)


# Envelope start 610 of `auv-track montecarlo --runs 1000 --seed 2026` (the draws of the acceptance tier), rounded:
# 0.4 m ahead of p_h at T_c and still 0.9 m off the path, it backs off to wait for p_h after T_c.
AHEAD = [
    ("initial.eta", [5.229, 6.251, 7.906, 0.290, 0.428]),
    ("initial.nu", [0.181, 0.275, -0.016, 0.279, -0.113]),
    ("disturbance.phase", 322.4),
    ("uncertainty.mode", "random"),
    ("uncertainty.delta", 0.3),
    ("simulation.seed", 333752871),
    ("simulation.duration", 14.0),
]
OFF = [("controller.surge.reverse_ramp", math.inf)]
# the turn window of mode 14 and the shorter lookahead base of mode 20 (later than this start's measurement)
# change how this start approaches: off / as measured, so that the two runs differ by reverse_ramp alone
AHEAD += [
    ("controller.guidance.turn_window", [math.inf, math.inf]),
    ("controller.guidance.lookahead", 0.2),
    ("controller.guidance.lookahead_final", 0.2),
]
AHEAD += list(CONTROLLER_ALONE)  # paper-v1's mechanism: no plan in front of it


@pytest.fixture(scope="module")
def ahead_runs():
    return simulate(load_scenario("paper", AHEAD + OFF)), simulate(load_scenario("paper", AHEAD))


def test_a_start_ahead_no_longer_reverses_after_tc(ahead_runs):
    off, on = ahead_runs
    assert off.completed and on.completed
    u_off, u_on = off["nu"][:, 0], on["nu"][:, 0]
    after = off.time >= TC
    assert np.mean(u_off[after] < 0.0) > 0.05  # the failure the option addresses
    assert np.mean(u_on[after] < 0.0) <= 0.01  # issue 10's bound
    # identical up to the ramp: the capture itself is untouched
    before = off.time < TC - RAMP
    assert np.array_equal(off["eta"][before], on["eta"][before])


def test_it_still_lands_on_the_reference(ahead_runs):
    _, on = ahead_runs
    distance = np.linalg.norm(on["eta"][:, :3] - on["reference"], axis=1)
    assert np.all(distance[on.time >= 12.0] <= 0.1)


def test_without_a_waiting_floor_it_still_forbids_reversing_after_tc():
    # the earlier default's pursuit guidance with no lower limit on alpha_u: the floor starts from -alpha_limit
    pursuit = [
        ("controller.surge.surge_min", -math.inf),
        ("controller.guidance.along_track", False),
        ("controller.guidance.lookahead", 3.0),
    ]
    off = simulate(load_scenario("paper", AHEAD + pursuit + OFF))
    on = simulate(load_scenario("paper", AHEAD + pursuit))
    after = on.time >= TC
    assert np.mean(off["nu"][after, 0] < 0.0) > 0.05
    assert np.mean(on["nu"][after, 0] < 0.0) <= 0.01
    # from T_c on the floor is surge_creep |p_h'| (0.4 in the default), |p_h'| by differences of the logged reference
    speed = np.linalg.norm(np.gradient(on["reference"], on.time, axis=0), axis=1)
    assert np.all(on["alpha"][after, 0] >= 0.4 * speed[after] - 1e-4)


def test_no_limit_at_all_steps_to_the_creep_at_tc():
    assert capture_floor(-math.inf, TC - 0.5, TC, RAMP, CREEP) == -math.inf
    assert capture_floor(-math.inf, TC, TC, RAMP, CREEP) == CREEP
