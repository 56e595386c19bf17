"""stable-baselines3 baselines (cnc_gym.agents.rl): training on the live and replayed envs, the
estimator interface, save / load without pickle, determinism and argument checks."""

import json
import pickle

import numpy as np
import pytest

from cnc_gym.machine.features import DEFAULT_LAYOUT
import torch

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack, VecNormalize  # noqa: E402

from cnc_gym.agents import rl  # noqa: E402
from cnc_gym.agents.baselines import CUT_TIME_FEATURE, EstimatorContext  # noqa: E402
from cnc_gym.agents.episodes import ReplayEstimationEnv, ToolSet, record_tools  # noqa: E402
from cnc_gym.agents.sb3_vec import SB3VecEnv  # noqa: E402
from cnc_gym.envs import soh_from_action  # noqa: E402
from cnc_gym.shop.scenarios import get_scenario  # noqa: E402

SCENARIO = "nasa-steel"
#: Short tool lives (7-8 passes) at a cheap sample rate.
SHORT = {"wear_scale": 4.0, "sample_rate": 1000.0}
N_STACK = 4
#: Small PPO rollouts for the tests (n_envs * n_steps steps per rollout).
SMALL_PPO = {"n_steps": 32, "batch_size": 32, "n_epochs": 4}


@pytest.fixture(scope="module")
def tools() -> ToolSet:
    return record_tools(SCENARIO, 2, seed=0, num_envs=2, **SHORT)


@pytest.fixture(scope="module")
def estimation_agent(tools) -> rl.RLAgent:
    return rl.train(tools, total_timesteps=2048, n_envs=4, seed=0, algo_kwargs={"n_steps": 64})


def _stacked_rows(observations: np.ndarray, n_stack: int = N_STACK) -> np.ndarray:
    """VecFrameStack's stacks along one tool life: zeros before the reset observation."""
    padded = np.concatenate([np.zeros((n_stack - 1, observations.shape[1]), np.float32), observations])
    return np.stack([padded[t : t + n_stack].reshape(-1) for t in range(observations.shape[0])])


def _assert_curve(curve) -> None:
    assert curve, "no episode ended during training"
    steps = [t for t, _, _ in curve]
    assert all(b > a for a, b in zip(steps, steps[1:]))
    assert all(np.isfinite(r) and length >= 1 for _, r, length in curve)


@pytest.mark.slow
def test_ppo_on_the_live_vector_env():
    # a live step machines a whole part (~40 ms here): one rollout of 2 x 16 parts, ~4 tool lives
    venv = SB3VecEnv(num_envs=2, seed=0, scenario=SCENARIO, **SHORT)
    agent = rl.train(venv, total_timesteps=32, seed=0, algo_kwargs={"n_steps": 16, "batch_size": 16, "n_epochs": 2})
    venv.close()
    _assert_curve(agent.learning_curve)
    assert agent.task == "estimation" and agent.algo == "ppo" and agent.stacked_size == N_STACK * DEFAULT_LAYOUT.size
    eval_env = SB3VecEnv(num_envs=2, seed=100, scenario=SCENARIO, **SHORT)
    result = rl.evaluate(agent, eval_env, n_episodes=2, seed=100)
    eval_env.close()
    assert result["n_episodes"] == len(result["episode_rewards"]) == 2
    # the env's rewards (-|SOH_est - SOH_true| per step) and evaluate's errors (from the
    # actions and info["soh"]) are the same numbers: the returns sum to -MAE x steps
    steps = result["n_episodes"] * result["mean_length"]
    assert -sum(result["episode_rewards"]) == pytest.approx(result["soh_mae"] * steps, rel=1e-5)
    assert result["mean_reward"] == pytest.approx(np.mean(result["episode_rewards"]), rel=1e-12)
    assert result["std_reward"] == pytest.approx(np.std(result["episode_rewards"]), rel=1e-9, abs=1e-12)


def test_replay_estimation_learns_and_evaluates(tools, estimation_agent):
    curve = estimation_agent.learning_curve
    _assert_curve(curve)
    assert curve[-1][1] > curve[0][1]  # the episode returns rose during training (-1.27 -> -0.57 when written)
    result = rl.evaluate(estimation_agent, tools, n_episodes=4, seed=1)
    # the same four episodes replayed here: evaluate's one sub-env is a ReplayEstimationEnv
    # seeded 1 that draws a tool at each reset; each step's action is the agent's on the
    # stacked rows, scored against the SOH after the pass it cuts
    env = ReplayEstimationEnv(tools)
    env.reset(seed=1)
    errors, returns, lengths = [], [], []
    for episode in range(4):
        if episode:
            env.reset()
        tool = tools[env.tool_index]
        rows = _stacked_rows(tool.observations)
        e = [abs(soh_from_action(estimation_agent.predict(rows[t])) - float(np.clip(tool.soh[t + 1], 0, 1)))
             for t in range(tool.passes)]
        errors += e
        returns.append(-sum(e))
        lengths.append(tool.passes)
    assert result["soh_mae"] == pytest.approx(np.mean(errors), rel=1e-9)
    np.testing.assert_allclose(result["episode_rewards"], returns, rtol=1e-6)  # the VecEnv's float32 rewards
    assert result["mean_length"] == np.mean(lengths)
    assert result["mean_reward"] == pytest.approx(np.mean(returns), rel=1e-6)
    constant = np.mean([np.abs(0.5 - np.clip(t.soh[1:], 0, 1)).mean() for t in tools])
    assert result["soh_mae"] < 0.7 * constant  # well below always answering SOH 0.5 (0.13 vs 0.29 when written)


def test_normalization_is_vec_normalize_exactly(tools, estimation_agent):
    n = estimation_agent.normalization
    venv = VecNormalize(VecFrameStack(DummyVecEnv([lambda: ReplayEstimationEnv(tools)]), N_STACK),
                        clip_obs=n.clip_obs, epsilon=n.epsilon)
    venv.obs_rms.mean, venv.obs_rms.var, venv.obs_rms.count = n.mean, n.var, n.count
    rows = _stacked_rows(tools[0].observations)
    np.testing.assert_array_equal(n(rows), venv.normalize_obs(rows))


def test_save_load_round_trip_reads_no_pickle(tools, estimation_agent, tmp_path, monkeypatch):
    estimation_agent.save(tmp_path / "agent")
    files = sorted(p.name for p in (tmp_path / "agent").iterdir())
    assert files == ["agent.json", "model.zip", "normalization.npz"]  # no temporary left, no .pkl
    meta = json.loads((tmp_path / "agent" / "agent.json").read_text())
    assert (meta["task"], meta["algo"], meta["n_stack"]) == ("estimation", "ppo", N_STACK)

    def refuse(*args, **kwargs):
        raise AssertionError("RLAgent.load unpickled something")

    import cloudpickle

    for module, name in ((pickle, "load"), (pickle, "loads"), (cloudpickle, "load"), (cloudpickle, "loads")):
        monkeypatch.setattr(module, name, refuse)
    monkeypatch.setattr(VecNormalize, "load", refuse)
    loaded = rl.RLAgent.load(tmp_path / "agent")
    monkeypatch.undo()
    rows = np.concatenate([_stacked_rows(t.observations) for t in tools])
    np.testing.assert_array_equal(loaded.predict(rows), estimation_agent.predict(rows))
    for field in ("mean", "var"):
        np.testing.assert_array_equal(getattr(loaded.normalization, field),
                                      getattr(estimation_agent.normalization, field))
    assert loaded.normalization.count == estimation_agent.normalization.count
    assert loaded.learning_curve == estimation_agent.learning_curve
    assert (loaded.task, loaded.algo, loaded.n_stack) == ("estimation", "ppo", N_STACK)


def test_estimator_interface_mirrors_vec_frame_stack(tools, estimation_agent):
    tool = tools[0]
    # what the agent acts on in the env: SB3's own VecFrameStack over a replay of this tool
    venv = VecFrameStack(DummyVecEnv([lambda: ReplayEstimationEnv(ToolSet([tool]))]), N_STACK)
    stacked = [venv.reset()[0]]
    for _ in range(tool.passes - 1):
        obs, _, _, _ = venv.step(np.zeros((1, 1), np.float32))
        stacked.append(obs[0])
    np.testing.assert_array_equal(np.stack(stacked), _stacked_rows(tool.observations)[:-1])
    # one row at a time, as the estimator predicts (a batched matmul may round differently)
    expected = [soh_from_action(estimation_agent.predict(row)) for row in stacked]

    ctx = EstimatorContext.from_scenario(get_scenario(SCENARIO))
    for first in (tool.observations[0], None):  # None: the reset observation rebuilt from the first pass
        estimation_agent.reset(ctx, first_observation=first)
        got = [estimation_agent.estimate().soh] if first is not None else []
        for k, obs in enumerate(tool.observations[1:-1]):
            estimation_agent.update(obs)
            est = estimation_agent.estimate()
            assert np.isnan(est.soh_std)  # est.soh: against the VecFrameStack replay below (got == expected)
            assert est.vb == pytest.approx((1.0 - est.soh) * ctx.vb_limit)
            assert est.rul_seconds >= 0 or (np.isnan(est.rul_seconds) and k + 1 < rl.RUL_MIN_POINTS)
            got.append(est.soh)
        times = tool.observations[1:-1, CUT_TIME_FEATURE][-rl.RUL_WINDOW :]
        assert 0 <= est.rul_seconds < np.inf  # the SOH fell over the window, or reached 0
        assert est.rul_passes == pytest.approx(est.rul_seconds / np.diff(times).mean())
        assert got == (expected if first is not None else expected[1:])


def test_estimator_before_any_observation_and_misuse(tools, estimation_agent):
    ctx = EstimatorContext.from_scenario(get_scenario(SCENARIO))
    estimation_agent.reset(ctx)
    assert all(np.isnan(v) for v in vars(estimation_agent.estimate()).values())
    with pytest.raises(ValueError, match="observation"):
        estimation_agent.update(np.zeros(19))
    with pytest.raises(ValueError, match="stacked_observations"):
        estimation_agent.predict(np.zeros((2, DEFAULT_LAYOUT.size)))


@pytest.mark.parametrize("algo", ["dqn", "ppo"])
def test_maintenance_trains_evaluates_and_round_trips(tools, algo, tmp_path):
    algo_kwargs = {"learning_starts": 100, "target_update_interval": 200} if algo == "dqn" else SMALL_PPO
    env_kwargs = {"shift_passes": 40}
    agent = rl.train(tools, task="maintenance", algo=algo, total_timesteps=480, n_envs=2, seed=0,
                     algo_kwargs=algo_kwargs, env_kwargs=env_kwargs)
    _assert_curve(agent.learning_curve)
    result = rl.evaluate(agent, tools, n_episodes=2, seed=3, env_kwargs=env_kwargs)
    assert "soh_mae" not in result and result["mean_length"] == 40
    assert result["mean_reward"] == pytest.approx(np.mean(result["episode_rewards"]), rel=1e-12)
    assert result["std_reward"] == pytest.approx(np.std(result["episode_rewards"]), rel=1e-9, abs=1e-12)
    rows = np.concatenate([_stacked_rows(t.observations) for t in tools])
    actions = agent.predict(rows)
    agent.reset(EstimatorContext.from_scenario(get_scenario(SCENARIO)))  # a maintenance agent: a shift starts
    # the first observation starts its history: the decision on the first stacked row
    assert agent.act(tools[0].observations[0], broke=False) == actions[0]
    with pytest.raises(ValueError, match="task"):
        agent.update(tools[0].observations[1])  # not an estimator
    loaded = rl.RLAgent.load(agent.save(tmp_path / algo))
    np.testing.assert_array_equal(loaded.predict(rows), actions)


@pytest.mark.slow
def test_same_seed_same_parameters(tools):
    def parameters(seed: int) -> dict:
        agent = rl.train(tools, total_timesteps=256, n_envs=2, seed=seed, algo_kwargs=SMALL_PPO)
        return agent.model.policy.state_dict(), agent.normalization

    (a, norm_a), (b, norm_b), (c, _) = parameters(0), parameters(0), parameters(1)
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a)
    np.testing.assert_array_equal(norm_a.mean, norm_b.mean)
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_threads_are_restored(tools):
    before = torch.get_num_threads()
    rl.train(tools, total_timesteps=64, n_envs=2, seed=0, algo_kwargs=SMALL_PPO)
    assert torch.get_num_threads() == before


@pytest.mark.parametrize("kwargs, field", [
    ({"task": "regression"}, "task"),
    ({"algo": "sac"}, "algo"),
    ({"algo": "dqn"}, "algo"),  # estimation has a continuous action
    ({"total_timesteps": 0}, "total_timesteps"),
    ({"seed": -1}, "seed"),
    ({"n_stack": 0}, "n_stack"),
    ({"n_envs": 0}, "n_envs"),
    ({"policy_kwargs": {"activation_fn": torch.nn.ReLU}}, "policy_kwargs"),
    ({"algo_kwargs": [1]}, "algo_kwargs"),
    ({"algo_kwargs": {"seed": 3}}, "algo_kwargs"),
])
def test_bad_arguments_name_the_field(tools, kwargs, field):
    with pytest.raises(ValueError, match=field):
        rl.train(tools, **kwargs)


def test_bad_envs_are_refused(tools, estimation_agent):
    with pytest.raises(ValueError, match="env"):
        rl.train(42)
    venv = SB3VecEnv(num_envs=2, seed=0, scenario=SCENARIO, **SHORT)
    with pytest.raises(ValueError, match="maintenance"):  # a Box action cannot be a replacement decision
        rl.train(venv, task="maintenance")
    with pytest.raises(ValueError, match="n_envs"):
        rl.train(venv, n_envs=3)
    venv.close()
    with pytest.raises(ValueError, match="n_episodes"):
        rl.evaluate(estimation_agent, tools, n_episodes=0)


def test_training_leaves_no_logger_folders(tools):
    import tempfile
    from pathlib import Path

    before = {p.name for p in Path(tempfile.gettempdir()).glob("SB3-*")}
    rl.train(tools, total_timesteps=64, n_envs=2, seed=3, algo_kwargs={"n_steps": 32, "batch_size": 32})
    assert {p.name for p in Path(tempfile.gettempdir()).glob("SB3-*")} == before
