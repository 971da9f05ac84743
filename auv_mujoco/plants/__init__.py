"""Plants behind one interface (:class:`~auv_mujoco.plants.base.Plant`).

``ode`` is the analytic model of Eqs (4)-(5); ``mujoco`` is the MJCF scene
with hydrodynamics applied as forces.  The simulation loop never asks which
one it drives.
"""

from .base import Plant, PlantState

__all__ = ["Plant", "PlantState"]
