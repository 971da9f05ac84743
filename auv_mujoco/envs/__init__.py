"""Gymnasium environments (registered by ``import auv_mujoco``).

* ``auv_mujoco/Tracking-v0``: the analytic plant (``tracking.TrackingEnv``);
  ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` gives
  ``vector.TrackingVectorEnv``, N runs stepped at once on the batch path;
* ``auv_mujoco/TrackingMuJoCo-v0``: the MuJoCo plant
  (``tracking.TrackingMuJoCoEnv``), with ``render_mode="human"``.

See ``docs/gymnasium.md``.
"""

from __future__ import annotations

IDS = ("auv_mujoco/Tracking-v0", "auv_mujoco/TrackingMuJoCo-v0")
# the registration's max_episode_steps (gymnasium.make wraps the env in TimeLimit with it): the default
# scenario's episode, 40 s at dt = 1 ms, one sample a step (tests/test_gym_env.py checks it against the
# scenario); a longer episode (another duration or dt) needs make(..., max_episode_steps=N)
DEFAULT_EPISODE_STEPS = 40_000


def register_envs() -> bool:
    """Register both ids with gymnasium (once); False if gymnasium is missing."""
    try:
        import gymnasium
    except ImportError:
        return False
    if IDS[0] not in gymnasium.registry:
        gymnasium.register(
            IDS[0],
            entry_point="auv_mujoco.envs.tracking:TrackingEnv",
            vector_entry_point="auv_mujoco.envs.vector:TrackingVectorEnv",
            max_episode_steps=DEFAULT_EPISODE_STEPS,
        )
    if IDS[1] not in gymnasium.registry:
        gymnasium.register(
            IDS[1], entry_point="auv_mujoco.envs.tracking:TrackingMuJoCoEnv", max_episode_steps=DEFAULT_EPISODE_STEPS
        )
    return True
