"""[sensors]: delay in samples, bias and Gaussian noise on what the controller sees."""

from __future__ import annotations

import numpy as np
import pytest

from auv_mujoco.components.sensors import SensorParams, Sensors
from auv_mujoco.engine.simulation import simulate


def test_delay_bias_and_noise_statistics():
    p = SensorParams(
        eta_noise=(0.1, 0.0, 0.0, 0.0, 0.0),
        nu_noise=(0.0, 0.0, 0.0, 0.0, 0.02),
        eta_bias=(0.0, 1.0, 0.0, 0.0, 0.0),
        delay=3,
    )
    sens = Sensors(p, seed=1)
    seen = []
    for k in range(20000):
        eta, nu = sens.measure((float(k), 0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, float(k)))
        seen.append(eta + nu)
    seen = np.array(seen)
    k = np.arange(20000)
    truth = np.maximum(k - 3, 0)  # delayed by 3 samples; the initial state before that
    assert np.std(seen[:, 0] - truth) == pytest.approx(0.1, rel=0.03)
    assert np.std(seen[:, 9] - truth) == pytest.approx(0.02, rel=0.03)
    assert abs(np.mean(seen[:, 0] - truth)) < 3 * 0.1 / np.sqrt(20000)
    np.testing.assert_array_equal(seen[:, 1], 1.0)  # bias only
    np.testing.assert_array_equal(seen[:, 2], 0.0)


def test_noise_reaches_the_controller_not_the_plant_log(repaired):
    """The logged eta is the plant's; with noise on, the commands differ from the noiseless run."""
    short = [("simulation.duration", 0.5)]
    clean = simulate(repaired.with_overrides(short))
    noisy = simulate(repaired.with_overrides(short + [("sensors.eta_noise", [0.05, 0.05, 0.05, 0.01, 0.01])]))
    assert clean.completed and noisy.completed
    assert not np.allclose(clean["command"], noisy["command"])
    np.testing.assert_array_equal(clean["eta"][0], noisy["eta"][0])  # the same start, the plant's state
    again = simulate(repaired.with_overrides(short + [("sensors.eta_noise", [0.05, 0.05, 0.05, 0.01, 0.01])]))
    np.testing.assert_array_equal(again.log, noisy.log)  # seeded
