"""Interfaces: a controller computes a command, a trigger decides when it is sent.

Controllers and triggers are registered by name (entry-point groups
``auv_mujoco.controllers`` and ``auv_mujoco.triggers``).  Each declares a
frozen ``Params`` dataclass (built with :func:`auv_mujoco.base.params.param`)
that the scenario's ``[controller]`` / ``[trigger]`` table is validated
against, and is constructed as ``cls(params, scenario)``.

A component says whether it has a compiled kernel through
:meth:`Controller.kernel_spec` / :meth:`Trigger.kernel_spec`: a
:class:`ControllerKernelSpec` / :class:`TriggerKernelSpec`, or None.  The
engine picks the loop from that answer alone: with kernels, the compiled
closed loop (``auv_mujoco.engine.kernel``, instantiated for these kernels by
``auv_mujoco.engine.loops``) calls them directly; without, the Python loop calls
``compute`` / ``update``.  The built-in components and a plugin use the
same interface, so a plugin that brings a numba kernel runs in the same
compiled loop as a built-in.  A subclass that overrides ``compute`` (``update``) without
overriding ``kernel_spec`` is a new component: it has no kernel until it
declares one.  ``docs/plugins.md`` has both kinds of plugin.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from auv_mujoco.base.errors import SimulationFailure

CHANNELS = ("u", "q", "r")


def output_layout(diagnostics) -> tuple[int, int, int]:
    """(width, command, velocity_error) of a controller kernel's output vector ``out``: the target point
    (3), then each diagnostic (3 each, in ``DIAGNOSTICS`` order), then the command tau_a (3);
    ``velocity_error`` is the offset of the diagnostic named "velocity_error" (v_e, which the paper's
    trigger (48) reads), or -1 if the controller has none (the triggers then see v_e = 0)."""
    names = tuple(diagnostics)
    command = 3 + 3 * len(names)
    velocity_error = 3 + 3 * names.index("velocity_error") if "velocity_error" in names else -1
    return command + 3, command, velocity_error


def new_method_has_no_kernel(cls, per_sample: str, base) -> None:
    """A subclass that overrides the per-sample method but not ``kernel_spec`` is a new component: the kernel
    it inherited computes its parent's method, not its own, so it gets the base's answer (no kernel)."""
    if per_sample in cls.__dict__ and "kernel_spec" not in cls.__dict__:
        cls.kernel_spec = base.kernel_spec


def unknown_failure(code: int) -> str:
    return f"controller failure code {code}"


class ControllerKernelSpec(NamedTuple):
    """A controller's compiled kernel: what the compiled loop calls at every sample.

    ``step(params, state, t, eta, nu, reference, saturated, out) -> (code, channel)`` is a numba-compiled
    function defined at the top level of an importable module (``auv_mujoco.core.jit.compiled`` or
    ``numba.njit``), called with

    * ``params``: :attr:`params` (any value numba can type: a NamedTuple of floats and tuples);
    * ``state``: a float64 array of :attr:`state_shape`, zeros at t = 0, the controller's own, updated in
      place;
    * ``t`` (float), ``eta``, ``nu`` (5-tuples of floats), ``reference`` (``reference.ReferenceSample``:
      p, dp, ddp, 3-tuples), ``saturated`` (3-tuple of bools: the previous sample's clipping by (6));
    * ``out``: the float64 output vector of :func:`output_layout` of the controller's ``DIAGNOSTICS``,
      to be filled (target, diagnostics, command).

    It returns ``(0, 0)``, or ``(code, channel)`` with 1 <= code <= 99 to stop the run at this sample
    (``failure_reason(code)`` is the message, channel 0/1/2 is u/q/r).
    """

    step: Any
    params: Any
    state_shape: tuple
    failure_reason: Callable[[int], str] = unknown_failure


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
    CAPTURE: str = "off"
    """What ``[capture] mode = "auto"`` (the default) means in front of this controller: "off", or "planned" for
    a controller version that carries the planned capture (``paper-v2``; ``auv_mujoco/engine/capture.py``).
    A plugin or a baseline runs from t = 0 unless its scenario asks for the capture."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        new_method_has_no_kernel(cls, "compute", Controller)

    def kernel_spec(self) -> ControllerKernelSpec | None:
        """The compiled kernel that computes what :meth:`compute` does, or None (the Python loop)."""
        return None

    @abstractmethod
    def __init__(self, params, scenario): ...

    @abstractmethod
    def reset(self) -> None:
        """Forget all internal state (filters, bounds)."""

    @abstractmethod
    def compute(self, t, eta, nu, reference, saturated) -> ControlOutput:
        """One sample.  ``saturated`` flags, per channel, whether the command
        applied over the previous sampling period was clipped by (6)."""


class TriggerKernelSpec(NamedTuple):
    """A trigger's compiled kernel.

    ``update(params, state, k, t, command, velocity_error) -> (held, fired, internal)`` is a numba-compiled
    top-level function: ``params`` is :attr:`params`; ``state`` a float64 array, :attr:`initial_state` at
    t = 0, updated in place; ``k`` the sample, ``t`` its time; ``command`` and ``velocity_error`` 3-tuples
    (tau_a and v_e); it returns three 3-tuples as :meth:`Trigger.update` does.
    """

    update: Any
    params: Any
    initial_state: np.ndarray


class Trigger(ABC):
    """Decides, per channel, when the held command tau_bar is updated."""

    Params: type

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        new_method_has_no_kernel(cls, "update", Trigger)

    def kernel_spec(self) -> TriggerKernelSpec | None:
        """The compiled kernel that computes what :meth:`update` does, or None (the Python loop)."""
        return None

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


class KernelController(Controller):
    """A controller that is its compiled kernel: write the kernel and :meth:`kernel` (its
    :class:`ControllerKernelSpec`); :meth:`compute` runs the same kernel for the Python loop, so the two
    engines compute the same numbers."""

    def __init__(self, params, scenario):
        self.params = params
        self.scenario = scenario
        self.reset()

    @abstractmethod
    def kernel(self) -> ControllerKernelSpec:
        """The kernel this controller is (what :meth:`compute` runs)."""

    def kernel_spec(self) -> ControllerKernelSpec | None:
        return self.kernel()

    def reset(self) -> None:
        from auv_mujoco.core.jit import Entry  # here: the interfaces are imported by the CLI, which needs no numba

        spec = self.kernel()
        self._spec = spec
        self._step = Entry(spec.step)
        self.state = np.zeros(spec.state_shape)
        self.out = np.zeros(output_layout(self.DIAGNOSTICS)[0])

    def compute(self, t, eta, nu, reference, saturated) -> ControlOutput:
        spec = self._spec
        code, channel = self._step(
            spec.params,
            self.state,
            float(t),
            tuple(float(x) for x in eta),
            tuple(float(x) for x in nu),
            reference,
            tuple(bool(s) for s in saturated),
            self.out,
        )
        if code != 0:
            raise SimulationFailure(CHANNELS[channel], spec.failure_reason(code))
        return output_of(self.out.tolist(), self.DIAGNOSTICS)


def output_of(out: list, diagnostics) -> ControlOutput:
    """The :class:`ControlOutput` of a kernel's output vector (:func:`output_layout`)."""
    _, command, velocity_error = output_layout(diagnostics)
    parts = tuple(tuple(out[3 + 3 * j : 6 + 3 * j]) for j in range(len(diagnostics)))
    v_e = tuple(out[velocity_error : velocity_error + 3]) if velocity_error >= 0 else (0.0, 0.0, 0.0)
    return ControlOutput(tuple(out[command : command + 3]), v_e, parts, tuple(out[0:3]))


class KernelTrigger(Trigger):
    """A trigger that is its compiled kernel: write the kernel and :meth:`kernel` (its
    :class:`TriggerKernelSpec`); :meth:`update` runs the same kernel for the Python loop."""

    def __init__(self, params, scenario):
        self.params = params
        self.scenario = scenario
        self.reset()

    @abstractmethod
    def kernel(self) -> TriggerKernelSpec:
        """The kernel this trigger is (what :meth:`update` runs)."""

    def kernel_spec(self) -> TriggerKernelSpec | None:
        return self.kernel()

    def reset(self) -> None:
        from auv_mujoco.core.jit import Entry  # here: the interfaces are imported by the CLI, which needs no numba

        spec = self.kernel()
        self._spec = spec
        self._update = Entry(spec.update)
        self.state = np.array(spec.initial_state, dtype=float)

    def update(self, k: int, t, output: ControlOutput):
        return self._update(
            self._spec.params,
            self.state,
            int(k),
            float(t),
            tuple(float(x) for x in output.command),
            tuple(float(x) for x in output.velocity_error),
        )
