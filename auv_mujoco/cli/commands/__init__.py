"""Subcommands of ``auv-track``, one module each (see ``auv_mujoco.cli``)."""
