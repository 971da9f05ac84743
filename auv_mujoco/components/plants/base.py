"""The plant interface shared by the analytic and the MuJoCo plants.

A plant advances the vehicle over one sampling period with the applied
torques held constant (zero-order hold), the disturbance omega(t) and the
model uncertainty Delta of that period.  It reports its state; it knows
nothing about controllers.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, NamedTuple


class PlantState(NamedTuple):
    """Time (s), eta = (x, y, z, theta, psi) and nu = (u, v, w, q, r);
    ``full``: a 6-DOF plant's whole state (``plants.remus_ode``), else empty."""

    t: float
    eta: tuple
    nu: tuple
    full: tuple = ()


class PlantKernelSpec(NamedTuple):
    """A 5-DOF plant's compiled kernel: what the compiled loop's 5-DOF stage (``kernel.run_chunk``) calls.

    ``advance(params, s, t0, k, tau, delta, phase) -> (s_next, code)`` is a numba-compiled top-level function
    of an importable module: ``params`` is :attr:`params` (any value numba can type), ``s`` the state
    (x, y, z, theta, psi, u, v, w, q, r) at sample k (time t0 + k dt), ``tau`` the three torques held over
    the period, ``delta`` the 11 uncertainty values of Eq. (8), ``phase`` the disturbance phase; it returns the
    state at sample k + 1 and 0, or a code 1 ... 49 that stops the run (``failure_reason(code, state)`` is
    its message).  ``plants.ode.advance`` is the built-in one.
    """

    advance: Any
    params: Any
    failure_reason: Callable[[int, Any], str]


PAPER_HULLS = ("paper-5dof", "roll-constrained")
"""The analytic models of the paper vehicle that a capture plans on (:meth:`Plant.capture_hull`)."""


def capture_model(plant_cls, scenario) -> str | None:
    """``plant_cls.capture_hull(scenario)`` where it names a model (None: it names none, or the class has no such
    method; an older plugin's True is not a name): the one reading of the answer, for the engine's capture and
    the scenario's own check of ``capture.planner``."""
    method = getattr(plant_cls, "capture_hull", None)
    hull = method(scenario) if callable(method) else None
    return hull if isinstance(hull, str) else None


class Plant(ABC):
    """One sampling period at a time.

    Subclasses are constructed as ``Plant(scenario)``; ``dt`` is
    the scenario's sampling period.  ``advance`` raises
    :class:`~auv_mujoco.base.errors.SimulationFailure` (channel ``"plant"``) on a
    non-finite state or a physics-engine warning.
    """

    dt: float

    LOOPS = ("analytic-5dof", "mujoco-5dof", "remus100-analytic")
    """The compiled loop's plant stages (``auv_mujoco.engine.kernel``: run_chunk, run_mujoco_chunk, remus_chunk)."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "advance" in cls.__dict__ and "compiled_loop" not in cls.__dict__:
            cls.compiled_loop = Plant.compiled_loop  # a new advance is a new plant: no kernel
        if "advance" in cls.__dict__ and "capture_hull" not in cls.__dict__:
            cls.capture_hull = Plant.capture_hull  # nor the model hull's dynamics

    @classmethod
    def compiled_loop(cls, scenario) -> str | None:
        """Which of :data:`LOOPS` computes what :meth:`advance` does for ``scenario``, or None (the
        Python loop).  A class method: the engine asks before building the plant (a MuJoCo model)."""
        return None

    @classmethod
    def capture_hull(cls, scenario) -> str | None:
        """The analytic model whose dynamics are this plant's hull for ``scenario`` (``vehicle.model``:
        ``"paper-5dof"``, Eqs (4)-(5), or ``"roll-constrained"``), so that the planned capture's plans, solved
        on that model hull in calm water (``engine/capture.py``), arrive where they were solved when this plant
        flies them; None where there is none.  ``[capture] mode = "auto"`` flies the capture only where there
        is one, and plans on it.  None unless a plant says so."""
        return None

    @classmethod
    def kernel_spec(cls, scenario) -> PlantKernelSpec | None:
        """The compiled kernel of a plant whose :meth:`compiled_loop` is "analytic-5dof" (the 5-DOF stage
        calls it), or None; the MuJoCo and REMUS 100 stages have their plant built in."""
        return None

    @abstractmethod
    def reset(self, eta, nu, t: float = 0.0) -> PlantState:
        """Set the state; return it."""

    @abstractmethod
    def advance(self, tau, delta) -> PlantState:
        """Integrate one sampling period with ``tau = (tau_u, tau_q, tau_r)``
        held and the 11 uncertainty values ``delta``; return the new state."""

    @property
    @abstractmethod
    def state(self) -> PlantState:
        """The current state."""

    def close(self) -> None:
        """Release resources (a renderer, a model)."""
