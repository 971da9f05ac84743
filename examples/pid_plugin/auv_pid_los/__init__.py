"""An example auv-mujoco plugin: a PID on the line-of-sight errors (``docs/plugins.md``).

Two implementations of one law: :class:`PidLosController` in plain Python
(it runs on the Python loop) and :class:`CompiledPidLosController`, which
declares a numba kernel and so runs on the compiled loop, on both plants,
in batches, at close to a built-in's speed (benchmarks/bench_plugin.py); :class:`SendOnDeltaTrigger` is a compiled trigger plugin and
:class:`QuadraticDragPlant` a compiled plant plugin.
"""

from .pid import CompiledPidLosController, PidLosController, PidLosParams, pid_los_step
from .quadratic_drag import QuadraticDragPlant, quadratic_drag_advance
from .send_on_delta import SendOnDeltaTrigger, send_on_delta_update

__all__ = [
    "CompiledPidLosController",
    "PidLosController",
    "PidLosParams",
    "QuadraticDragPlant",
    "SendOnDeltaTrigger",
    "pid_los_step",
    "quadratic_drag_advance",
    "send_on_delta_update",
]
