"""The components layer: plants, vehicles, actuators, sensors, current, uncertainty (the controllers and
triggers are in ``auv_mujoco.controllers``, the same layer). Imports base and core only.
"""
