"""Interfaces: a controller computes a command, a trigger decides when it is sent.

Controllers and triggers are registered by name (entry-point groups
``auv_mujoco.controllers`` and ``auv_mujoco.triggers``).  Each declares a
frozen ``Params`` dataclass (built with :func:`auv_mujoco.params.param`)
that the scenario's ``[controller]`` / ``[trigger]`` table is validated
against, and is constructed as ``cls(params, scenario)``.

The built-in components put compiled blocks behind these interfaces, and
the compiled closed loop (``auv_mujoco.kernel``) calls those blocks
directly.  A plugin written in plain Python implements the same methods
and runs in the Python loop (``simulation.simulate(..., engine="python")``,
chosen automatically for it); ``docs/plugins.md`` has an example.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

CHANNELS = ("u", "q", "r")


class ControlOutput(NamedTuple):
    """What a controller hands to the trigger at one sample.

    ``command`` is the control law's torque (tau_au, tau_aq, tau_ar);
    ``velocity_error`` is v_e per channel (the paper's trigger (48) needs
    it); ``diagnostics`` holds one 3-tuple per name in the controller's
    ``DIAGNOSTICS``, in that order; ``target`` is the LOS target point.
    """

    command: tuple
    velocity_error: tuple
    diagnostics: tuple
    target: tuple


class Controller(ABC):
    """Maps (time, state, reference, saturation flags) to a command."""

    Params: type
    DIAGNOSTICS: tuple[str, ...] = ()

    @abstractmethod
    def __init__(self, params, scenario): ...

    @abstractmethod
    def reset(self) -> None:
        """Forget all internal state (filters, bounds)."""

    @abstractmethod
    def compute(self, t, eta, nu, reference, saturated) -> ControlOutput:
        """One sample.  ``saturated`` flags, per channel, whether the command
        applied over the previous sampling period was clipped by (6)."""


class Trigger(ABC):
    """Decides, per channel, when the held command tau_bar is updated."""

    Params: type

    @abstractmethod
    def __init__(self, params, scenario): ...

    @abstractmethod
    def reset(self) -> None: ...

    @abstractmethod
    def update(self, k: int, t, output: ControlOutput):
        """Return (held, fired, internal), each a 3-tuple: the held command
        tau_bar per channel, whether each channel transmitted at this sample,
        and the trigger's own per-channel value worth logging (mu for the
        paper's).  Tuples, not lists: the loop concatenates them into the log row."""
