"""auv-mujoco: the paper's event-triggered predefined-time H-infinity AUV
controller on an analytic and a MuJoCo plant, with its study.

Quick use::

    from auv_mujoco import load_scenario, simulate
    results = simulate(load_scenario())          # the embedded paper scenario
    print(results.summary()["mean_abs_error"])
"""

__version__ = "0.1.0"

from .scenario import load_scenario  # noqa: E402
from .simulation import simulate  # noqa: E402

__all__ = ["load_scenario", "simulate", "__version__"]
