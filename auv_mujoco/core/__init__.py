"""The core layer: the compiled blocks (numba) and the log's layout, with the controllers' blocks in
``auv_mujoco.controllers``. Imports numpy, numba and core only.
"""
