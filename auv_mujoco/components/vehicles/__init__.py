"""Vehicle models other than the paper's Eq. (5) (which lives in ``auv_mujoco.core.vehicle``)."""
