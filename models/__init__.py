"""Scenario files (TOML) and the MJCF scene; installed as ``auv_mujoco.models``."""
