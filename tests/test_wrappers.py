"""The Gymnasium wrappers users stack on CNCMill-v0, and ``make_vec(..., "async")`` (issue 13,
sec. 3): each runs over an episode boundary and does what it says."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import (FlattenObservation, FrameStackObservation, NormalizeObservation,
                                RecordEpisodeStatistics)

import cnc_gym  # noqa: F401

FAST = dict(scenario="steel-slot", pass_budget=3)


def _run(env, steps):
    obs, _ = env.reset(seed=0)
    out, infos = [obs], []
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(env.action_space.sample())
        out.append(obs)
        infos.append(info)
        if terminated or truncated:
            obs, _ = env.reset()
            out.append(obs)
    return np.array(out), infos


def test_record_episode_statistics_reports_the_episode():
    env = RecordEpisodeStatistics(gym.make("CNCMill-v0", **FAST))
    env.action_space.seed(0)
    _, infos = _run(env, 3)
    episode = infos[-1]["episode"]  # the third step truncates at the pass budget
    assert episode["l"] == 3 and -3.0 <= episode["r"] <= 0.0


class _Recorder(gym.ObservationWrapper):
    """Keeps every raw observation (reset and step) that the wrapper above it sees."""

    def __init__(self, env):
        super().__init__(env)
        self.seen = []

    def observation(self, observation):
        self.seen.append(np.array(observation, dtype=np.float64))
        return observation


def test_normalize_observation_standardises_the_features():
    recorder = _Recorder(gym.make("CNCMill-v0", **FAST))
    env = NormalizeObservation(recorder)
    env.action_space.seed(0)
    obs, _ = _run(env, 6)
    assert np.all(np.isfinite(obs)) and obs.shape[1] == env.observation_space.shape[0]
    raw = np.array(recorder.seen)
    n = len(raw)
    assert n == len(obs) == 9  # 3 resets (pass budget 3) + 6 steps
    # the running statistics are those of the raw observations pooled with RunningMeanStd's
    # prior (count 1e-4 at mean 0, variance 1), in closed form (not Chan's incremental update)
    prior = env.obs_rms.count - n
    assert prior == pytest.approx(1e-4)
    mean = raw.sum(axis=0) / (n + prior)
    var = (prior * (1.0 + mean**2) + ((raw - mean) ** 2).sum(axis=0)) / (n + prior)
    np.testing.assert_allclose(env.obs_rms.mean, mean, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(env.obs_rms.var, var, rtol=1e-5, atol=1e-12)
    varies = raw.var(axis=0) > 0.05  # where the prior's pseudo-sample is negligible: numpy's var
    assert varies.sum() >= 10
    np.testing.assert_allclose(env.obs_rms.var[varies], raw.var(axis=0)[varies], rtol=1e-3)
    # the last output is the last raw observation standardised with the statistics after it
    np.testing.assert_allclose(obs[-1], (raw[-1] - env.obs_rms.mean) / np.sqrt(env.obs_rms.var + env.epsilon),
                               rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("obs_mode", ["features", "signals"])
def test_frame_stack_and_flatten(obs_mode):
    base = gym.make("CNCMill-v0", obs_mode=obs_mode, **FAST)
    single = base.observation_space.shape
    env = FlattenObservation(FrameStackObservation(base, stack_size=4))
    env.action_space.seed(0)
    obs, _ = _run(env, 4)
    assert obs.shape[1] == 4 * int(np.prod(single)) == env.observation_space.shape[0]
    assert all(env.observation_space.contains(o) for o in obs)
    # the stack shifts: the last frame of step t is the second-to-last of step t + 1
    size = int(np.prod(single))
    np.testing.assert_array_equal(obs[2][-2 * size:-size], obs[1][-size:])


@pytest.mark.slow
def test_async_vector_env_equals_sync():
    actions = np.random.default_rng(0).uniform(-1, 1, (4, 2, 1)).astype(np.float32)
    results = {}
    for mode in ("sync", "async"):
        venv = gym.make_vec("CNCMill-v0", num_envs=2, vectorization_mode=mode, **FAST)
        obs, _ = venv.reset(seed=5)
        log = [obs]
        for a in actions:
            obs, rew, term, trunc, _ = venv.step(a)
            log += [obs, rew[:, None], term[:, None], trunc[:, None]]
        venv.close()
        results[mode] = log
    for a, b in zip(results["sync"], results["async"]):
        np.testing.assert_array_equal(a, b)
