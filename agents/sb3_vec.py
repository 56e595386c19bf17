"""stable-baselines3 ``VecEnv`` over cnc-gym's native vector env.

SB3 does not accept gymnasium vector envs. ``SB3VecEnv`` wraps ``CNCMillingVectorEnv`` with
SB3's semantics: ``step_wait`` returns ``dones = terminated | truncated``, resets finished
sub-envs at once, returns their reset observation and puts the last one in
``info["terminal_observation"]`` (with ``info["TimeLimit.truncated"]``).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from cnc_gym.envs import CNCMillingVectorEnv


class SB3VecEnv(VecEnv):
    """SB3 VecEnv of ``num_envs`` CNCMill-v0 environments in one batched simulator."""

    def __init__(self, num_envs: int = 8, seed: int | None = None, **env_kwargs) -> None:
        self.venv = CNCMillingVectorEnv(num_envs, **env_kwargs)
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._seed = seed
        self._actions = None

    def reset(self):
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None  # seed once; later resets continue the streams
        self.reset_infos = [dict(i) for i in self.venv.last_infos]
        return obs

    def step_async(self, actions) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, terminated, truncated, _ = self.venv.step(self._actions)
        infos = [dict(i) for i in self.venv.last_infos]
        dones = terminated | truncated
        if dones.any():
            for k in np.flatnonzero(dones):
                infos[k]["terminal_observation"] = obs[k].copy()
                infos[k]["TimeLimit.truncated"] = bool(truncated[k] and not terminated[k])
            reset_obs, _ = self.venv.reset(options={"reset_mask": dones})
            obs = obs.copy()
            obs[dones] = reset_obs[dones]
        return obs, rewards.astype(np.float32), dones, infos

    def seed(self, seed: int | None = None):
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def close(self) -> None:
        self.venv.close()

    # The sub-envs live in one batched simulator, not as separate objects: attributes and
    # methods are those of the vector env, read or called once and reported per index.
    def get_attr(self, attr_name, indices=None):
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]
