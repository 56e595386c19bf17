"""Test helper: one tool's passes on the live single env, recorded with the hidden truth."""

import gymnasium as gym
import numpy as np

import cnc_gym  # noqa: F401  (registers the envs)


def live_passes(seed: int, passes: int, **env_kwargs):
    """(observations (T + 1, features), VB (T + 1,)): ``CNCMill-v0(**env_kwargs)`` reset at
    ``seed`` (row 0: the reset observation, VB 0), then up to ``passes`` passes with no action."""
    env = gym.make("CNCMill-v0", **env_kwargs)
    obs, _ = env.reset(seed=seed)
    rows, vb = [obs], [0.0]
    for _ in range(passes):
        obs, _, term, trunc, info = env.step(np.zeros(1, np.float32))
        rows.append(obs)
        vb.append(info["vb"])
        if term or trunc:
            break
    return np.array(rows, dtype=float), np.array(vb)
