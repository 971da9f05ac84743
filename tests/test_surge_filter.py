"""The surge channel's DSC filter constant (``kappa_filter[0]``; docs/diagnosis.md, mode 17).

Table 3's kappa = 0.1 s is kept for pitch and yaw and in the literal reading; the
default halves it for surge. Checked in closed loop on the envelope start that
still reversed after T_c with 0.1 s, with reversing counted here from the logged
surge speed, and on the filter's lag behind a ramp against its steady state.
"""

from __future__ import annotations

import numpy as np
import pytest

from auv_mujoco.controllers.dsc_filter import filter_rate
from auv_mujoco.controllers.predefined_time import PredefinedTimeTerm, k_term
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import CONTROLLER_ALONE, load_scenario

TC = 5.0

# Envelope start 832 of `auv-track montecarlo --runs 1000 --seed 2026` (the draws of the acceptance tier), rounded:
# 6 m ahead of p_h and 4 m off the path, it turns back hard and slides sideways at 2.5 m/s just before T_c.
SLIDING = [
    ("initial.eta", [6.327, 13.132, 7.508, -0.172, -1.414]),
    ("initial.nu", [0.105, -0.066, -0.281, 0.284, 0.041]),
    ("disturbance.phase", 106.6),
    ("uncertainty.mode", "random"),
    ("uncertainty.delta", 0.3),
    ("simulation.seed", 860710658),
    ("simulation.duration", 16.0),
    # the turn-first cosines before mode 18, with which this start turns in place just before T_c; mode 18's
    # narrower turn-first changes its approach by itself
    ("controller.virtual_control.turn_first", [0.2, 0.5]),
    # and the lookahead base before mode 20, which also changes how it approaches
    ("controller.guidance.lookahead", 0.2),
    ("controller.guidance.lookahead_final", 0.2),
]
SLIDING += list(CONTROLLER_ALONE)  # paper-v1's mechanism: no plan in front of it
TABLE_3 = [("controller.kappa_filter", [0.1, 0.1, 0.1])]


@pytest.fixture(scope="module")
def sliding_runs():
    return simulate(load_scenario("paper", SLIDING + TABLE_3)), simulate(load_scenario("paper", SLIDING))


def reversing_after_tc(result):
    """The share of samples from T_c on with the surge speed u < 0."""
    after = result.time >= TC
    return float(np.mean(result["nu"][after, 0] < 0.0))


def test_the_sliding_start_no_longer_reverses_after_tc(sliding_runs):
    table3, default = sliding_runs
    assert table3.completed and default.completed
    assert reversing_after_tc(table3) > 0.01  # the failure the value addresses (2.5 % on this start)
    assert reversing_after_tc(default) <= 0.01  # issue 10's bound


def test_it_still_lands_on_the_reference(sliding_runs):
    _, default = sliding_runs
    distance = np.linalg.norm(default["eta"][:, :3] - default["reference"], axis=1)
    assert np.all(distance[default.time >= 2.0 * TC] <= 0.1)


def steady_lag(kt, kappa, a):
    """The lag e behind alpha = a t at which e' = 0: a = e / kappa + k(e), by bisection (k odd and increasing)."""
    lo, hi = 0.0, abs(a) * kappa  # k(e) e >= 0: the lag is at most |a| kappa
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mid / kappa + k_term(kt, mid) < abs(a) else (lo, mid)
    return np.copysign(0.5 * (lo + hi), a)


@pytest.mark.parametrize("kappa", [0.1, 0.05])
def test_the_filter_trails_a_falling_alpha_by_its_steady_lag(kappa):
    # (38)-(39) integrated (Heun, 0.1 ms) behind alpha = a t, a = -5 m/s^2 as at the end of a capture
    kt = PredefinedTimeTerm(0.9, 0.65, 1.0, TC).kterm()  # Table 3's theta, varphi, zeta; T_c = 5 s
    a, dt, alpha_c = -5.0, 1e-4, 0.0
    for n in range(int(round(1.0 / dt))):
        t = n * dt
        k1 = filter_rate(kt, a * t, alpha_c, kappa)
        k2 = filter_rate(kt, a * (t + dt), alpha_c + dt * k1, kappa)
        alpha_c += 0.5 * dt * (k1 + k2)
    lag = a * 1.0 - alpha_c
    assert lag == pytest.approx(steady_lag(kt, kappa, a), rel=1e-4)
    # at most |a| kappa: 0.5 m/s with Table 3's 0.1 s, 0.25 m/s with the default 0.05 s
    assert abs(lag) <= abs(a) * kappa


def test_the_literal_reading_and_the_earlier_default_keep_table_3():
    from auv_mujoco.studies.acceptance import EARLIER_DEFAULT

    assert list(load_scenario("paper-literal").controller.params.kappa_filter) == [0.1, 0.1, 0.1]
    assert dict(EARLIER_DEFAULT)["controller.kappa_filter"] == [0.1, 0.1, 0.1]
    assert list(load_scenario("paper").controller.params.kappa_filter) == [0.05, 0.1, 0.1]
