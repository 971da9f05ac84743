"""Plants behind one interface (:class:`~auv_mujoco.components.plants.base.Plant`).

``ode`` is the analytic model of Eqs (4)-(5); ``mujoco`` is the MJCF scene
with hydrodynamics applied as forces.  The Python loop drives either through
this interface alone; the compiled loop has a plant stage for each
(``kernel.run_chunk``, ``run_mujoco_chunk``, ``remus_chunk``), and a plant
says which one computes its ``advance`` through ``Plant.compiled_loop``.
"""

from .base import Plant, PlantKernelSpec, PlantState

__all__ = ["Plant", "PlantKernelSpec", "PlantState"]
