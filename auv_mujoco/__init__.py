"""auv-mujoco: the paper's event-triggered predefined-time H-infinity AUV
controller on an analytic and a MuJoCo plant, with its study.

Quick use::

    from auv_mujoco import load_scenario, simulate
    results = simulate(load_scenario())          # the embedded paper scenario
    print(results.summary()["mean_abs_error"])
"""

__version__ = "0.1.0"

# Installed, controllers/ and models/ live inside this package (pyproject's
# package-dir).  In a source checkout they are siblings of this folder: let
# the package find them there too, so that running from the repository root
# (python -m ..., a subprocess in the tests) imports the same modules.
import os as _os  # noqa: E402

_root = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if not _os.path.isdir(_os.path.join(__path__[0], "controllers")) and _os.path.isfile(
    _os.path.join(_root, "controllers", "__init__.py")
):
    __path__.append(_root)
del _os, _root

from .envs import register_envs as _register_envs  # noqa: E402

_register_envs()  # gymnasium ids auv_mujoco/Tracking-v0 and auv_mujoco/TrackingMuJoCo-v0


def __getattr__(name):
    # load_scenario and simulate on first use: importing the package (the CLI's
    # --help, --version) does not load numba and the compiled blocks
    if name == "load_scenario":
        from .schema.scenario import load_scenario

        return load_scenario
    if name == "simulate":
        from .engine.simulation import simulate

        return simulate
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["load_scenario", "simulate", "__version__"]
