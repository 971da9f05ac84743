"""stable-baselines3's VecEnv over the project's vector environment (the optional extra ``rl``).

SB3 takes its own ``VecEnv`` class, not Gymnasium's vector API: it expects
same-step autoreset, ``dones`` in place of terminated / truncated, one info
dict per sub-environment with the ended episode's last observation under
``terminal_observation`` and ``TimeLimit.truncated`` on a truncation.
:class:`SB3VecEnv` is that interface over a
:class:`~auv_mujoco.envs.vector.TrackingVectorEnv` made with
``autoreset_mode="SameStep"``: N analytic runs a step in compiled loops,
where SB3's ``DummyVecEnv`` would step N single environments in Python::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from auv_mujoco.envs.sb3 import SB3VecEnv

    venv = VecMonitor(SB3VecEnv(8, frame_skip=50, dtype="float32"))
    PPO("MlpPolicy", venv).learn(100_000)

Seeds: ``venv.seed(S)`` (SB3's convention: sub-environment j gets S + j)
gives each sub-environment its own study of seed S + j at the next reset.
Importing this module needs stable-baselines3 (``pip install
'auv-mujoco[rl]'``).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from .vector import TrackingVectorEnv


class SB3VecEnv(VecEnv):
    """``TrackingVectorEnv(num_envs, autoreset_mode="SameStep", **kwargs)`` as an SB3 VecEnv."""

    def __init__(self, num_envs: int = 1, **kwargs):
        kwargs = dict(kwargs, autoreset_mode="SameStep")
        self.venv = TrackingVectorEnv(num_envs, **kwargs)
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions = None

    def reset(self):
        seeds = list(self._seeds)
        seed = seeds if any(s is not None for s in seeds) else None
        obs, _ = self.venv.reset(seed=seed)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions):
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        infos = [
            {"episode_index": int(info["episode_index"][i]), "step": int(info["step"][i])} for i in range(self.num_envs)
        ]
        if dones.any():
            final = info["final_info"]
            for i in np.nonzero(dones)[0]:
                infos[i]["terminal_observation"] = info["final_obs"][i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                infos[i]["episode_index"] = int(final["episode_index"][i])
                if "failure" in final and final["_failure"][i]:
                    infos[i]["failure"] = final["failure"][i]
        return obs, reward.astype(np.float32), dones, infos

    def close(self):
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name, value, indices=None):
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._indices(indices))

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)
