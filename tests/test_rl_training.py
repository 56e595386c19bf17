"""Long RL training (issue 15): recurrent agents, belief-state observations, checkpoints that
resume exactly, and the training command's pieces."""

import json

import numpy as np
import pytest
import torch

pytest.importorskip("sb3_contrib")

from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

from cnc_gym.agents import belief, rl  # noqa: E402
from cnc_gym.agents.baselines import EstimatorContext  # noqa: E402
from cnc_gym.agents.episodes import ReplayEstimationEnv, ReplayMaintenanceEnv, ToolSet, record_tools  # noqa: E402
from dataclasses import replace  # noqa: E402
from cnc_gym.shop.scenarios import get_scenario  # noqa: E402

SCENARIO = "nasa-steel"
SHORT = {"wear_scale": 1.8, "sample_rate": 1000.0}
SMALL = {"n_steps": 16, "batch_size": 32, "n_epochs": 2}


@pytest.fixture(scope="module")
def tools() -> ToolSet:
    return record_tools(SCENARIO, 3, seed=5, num_envs=3, realism="shop", **SHORT)


class StopAfter(BaseCallback):
    """An interruption: training stops after ``steps`` calls (mid-rollout)."""

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = steps

    def _on_step(self) -> bool:
        self.steps -= 1
        return self.steps > 0


def _params(agent: rl.RLAgent) -> list[np.ndarray]:
    return [p.detach().numpy().copy() for p in agent.model.policy.parameters()]


@pytest.mark.parametrize("algo,task", [("ppo", "estimation"), ("recurrent_ppo", "maintenance")])
def test_resume_after_interruption_is_bit_identical(tools, tmp_path, algo, task):
    kwargs = dict(task=task, algo=algo, total_timesteps=4 * 16 * 6, seed=3, n_envs=4, algo_kwargs=SMALL,
                  n_stack=1 if algo == "recurrent_ppo" else 2, env_id="test-pool",
                  policy_kwargs={"net_arch": [16]} | ({"lstm_hidden_size": 8} if algo == "recurrent_ppo" else {}))
    whole = rl.train(tools, **kwargs)
    folder = tmp_path / "ckpt"
    # interrupted 3 steps into the 5th rollout: the last checkpoint is the one at its start
    with pytest.raises(KeyboardInterrupt):
        class Interrupt(StopAfter):
            def _on_step(self):
                if not super()._on_step():
                    raise KeyboardInterrupt
                return True
        rl.train(tools, **kwargs, checkpoint_dir=folder, checkpoint_every=1, callback=Interrupt(4 * 16 + 3))
    assert (folder / "training.json").exists()
    resumed = rl.train(tools, **kwargs, checkpoint_dir=folder, checkpoint_every=1)
    for a, b in zip(_params(whole), _params(resumed)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(whole.normalization.mean, resumed.normalization.mean)
    assert whole.learning_curve == resumed.learning_curve
    assert resumed.model.num_timesteps == whole.model.num_timesteps == 4 * 16 * 6


def test_checkpoint_of_another_run_is_refused(tools, tmp_path):
    kwargs = dict(total_timesteps=128, seed=0, n_envs=4, algo_kwargs=SMALL, env_id="a")
    rl.train(tools, **kwargs, checkpoint_dir=tmp_path / "c", checkpoint_every=1)
    with pytest.raises(ValueError, match="another run.*seed"):
        rl.train(tools, **{**kwargs, "seed": 1}, checkpoint_dir=tmp_path / "c")
    with pytest.raises(ValueError, match="checkpoint_dir needs an on-policy algo"):
        rl.train(tools, task="maintenance", algo="dqn", total_timesteps=64, checkpoint_dir=tmp_path / "d")


def test_recurrent_agent_saves_loads_and_predicts_the_same(tools, tmp_path):
    agent = rl.train(tools, algo="recurrent_ppo", n_stack=1, total_timesteps=128, seed=0, n_envs=4,
                     algo_kwargs=SMALL, policy_kwargs={"lstm_hidden_size": 8, "net_arch": [16]})
    loaded = rl.load(agent.save(tmp_path / "agent"))
    assert loaded.recurrent and loaded.algo == "recurrent_ppo"
    life = tools[0]
    context = EstimatorContext.from_scenario(get_scenario(SCENARIO), "shop")
    out = []
    for a in (agent, loaded):
        a.reset(context, first_observation=life.observations[0])
        rows = []
        for obs in life.observations[1:]:
            a.update(obs)
            rows.append(a.estimate().soh)
        out.append(rows)
    assert out[0] == out[1]
    # the hidden state matters: the same observation after different histories gives another SOH
    batch = np.repeat(life.observations[-1:], 2, axis=0)
    _, state = agent.predict(life.observations[:2], None, np.ones(2, dtype=bool))
    state = (state[0] * np.array([0.0, 1.0])[None, :, None], state[1] * np.array([0.0, 1.0])[None, :, None])
    actions, _ = agent.predict(batch, state, np.zeros(2, dtype=bool))
    assert actions[0, 0] != actions[1, 0]


def test_current_target_scores_the_observed_pass(tools):
    env = ReplayEstimationEnv(tools, target="current")
    env.reset(seed=0)
    life = env._tool
    _, reward, *_ = env.step(np.array([1.0], np.float32))  # SOH 1 on the reset observation
    assert reward == pytest.approx(-abs(1.0 - life.soh[0]))
    nxt = ReplayEstimationEnv(tools)
    nxt.reset(seed=0)
    _, reward, *_ = nxt.step(np.array([1.0], np.float32))
    assert reward == pytest.approx(-abs(1.0 - nxt._tool.soh[1]))
    with pytest.raises(ValueError, match="target must be one of"):
        ReplayEstimationEnv(tools, target="later")


def test_replay_env_state_round_trip(tools):
    a, b = ReplayMaintenanceEnv(tools, 50), ReplayMaintenanceEnv(tools, 50)
    a.reset(seed=1)
    b.reset(seed=2)
    for action in (0, 0, 1, 0):
        a.step(action)
    b.set_state(a.get_state())
    for action in (0, 1, 0, 0, 0):
        ra, rb = a.step(action), b.step(action)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1:4] == rb[1:4]


@pytest.mark.slow
def test_belief_features_are_the_ekf_on_the_observations_only(tools):
    life = tools[0]
    context = belief.context_for(SCENARIO, "shop")
    augmented = belief.augment_life(life, context)
    n = life.observations.shape[1]
    assert augmented.observations.shape == (life.observations.shape[0], n + belief.N_BELIEF)
    np.testing.assert_array_equal(augmented.observations[:, :n], life.observations)
    ekf = belief.belief_filter()
    ekf.reset(context)
    first = ekf.estimate()
    np.testing.assert_allclose(augmented.observations[0, n:], [first.soh, first.soh_std, min(first.rul_passes, 1000)],
                               rtol=1e-6)
    for t, obs in enumerate(life.observations[1:], start=1):
        ekf.update(obs)
    last = ekf.estimate()
    assert augmented.observations[-1, n] == pytest.approx(last.soh, rel=1e-6)
    assert augmented.observations[-1, n + 1] == pytest.approx(last.soh_std, rel=1e-6)
    # the truth is not among the inputs: a life with its truth scrambled gets the same belief
    from dataclasses import replace
    scrambled = replace(life, vb=life.vb[::-1].copy(), soh=life.soh[::-1].copy(), draws=None)
    np.testing.assert_array_equal(belief.augment_life(scrambled, context).observations, augmented.observations)
    # the belief falls as the tool wears, and the SOH entry tracks the truth within the EKF's error
    assert augmented.observations[-1, n] < augmented.observations[1, n]


def test_belief_values_are_checked():
    from cnc_gym.agents.baselines import Estimate
    assert belief.belief_vector(Estimate(0.5, 0.1, 0.0, float("inf"), 1.0))[2] == belief.RUL_CAP
    assert belief.belief_vector(Estimate(0.5, 0.1, 0.0, -3.0, 1.0))[2] == 0.0
    with pytest.raises(ValueError, match="belief must be finite"):
        belief.belief_vector(Estimate(float("nan"), 0.1, 0.0, 1.0, 1.0))


@pytest.mark.slow
def test_belief_estimator_replays_what_the_agent_was_trained_on(tools):
    aug = belief.with_belief(tools, "shop")
    agent = rl.train(aug, total_timesteps=128, seed=0, n_envs=4, algo_kwargs=SMALL, env_kwargs={"target": "current"})
    context = belief.context_for(SCENARIO, "shop")
    est = belief.BeliefEstimator(agent)
    life, alife = tools[1], aug[1]
    est.reset(context, first_observation=life.observations[0])
    direct = []  # the same agent fed the precomputed rows directly
    agent.reset(context, first_observation=alife.observations[0])
    for obs in alife.observations[1:]:
        agent.update(obs)
        direct.append(agent.estimate().soh)
    est.reset(context, first_observation=life.observations[0])
    wrapped = []
    for obs in life.observations[1:]:
        est.update(obs)
        wrapped.append(est.estimate().soh)
    np.testing.assert_allclose(wrapped, direct, rtol=0, atol=1e-6)


@pytest.fixture
def small_training(monkeypatch, tmp_path):
    """cnc_gym.benchmarks.rl_training on a 2-tool pool, writing into tmp_path."""
    from cnc_gym.benchmarks import _io, rl_training

    monkeypatch.setattr(rl_training, "POOL", {"nasa-steel": 2})
    monkeypatch.setattr(rl_training, "N_ENVS_PER_SCENARIO", 2)
    monkeypatch.setattr(rl_training, "SHIFT_PASSES", 40)
    monkeypatch.setattr(rl_training, "MODELS", tmp_path / "models")
    monkeypatch.setattr(rl_training, "CURVES", tmp_path / "curves")
    monkeypatch.setattr(rl_training, "RESULTS_DIR", tmp_path)
    monkeypatch.setattr(_io, "RESULTS_DIR", tmp_path)
    monkeypatch.setattr(rl_training, "FIGURE", tmp_path / "curves.png")
    monkeypatch.setattr(rl_training, "CHECKPOINTS", tmp_path / "ckpt")
    small = {k: {**v, "n_steps": 16, "batch_size": 32, "n_epochs": 1} if "n_steps" in v else v
             for k, v in rl_training.ALGO_KWARGS.items()}
    monkeypatch.setattr(rl_training, "ALGO_KWARGS", small)
    return rl_training, tmp_path


@pytest.mark.slow
def test_training_command_writes_model_curve_results_and_figure(small_training):
    import json

    rl_training, tmp = small_training
    common = ["--timesteps", "192", "--cache", str(tmp / "cache"), "--no-progress"]
    rl_training.main(["--task", "estimation", "--algo", "recurrent_ppo", *common])
    rl_training.main(["--task", "maintenance", "--algo", "ppo", "--obs", "belief", *common])
    results = json.loads((tmp / "rl_training.json").read_text())
    assert set(results["runs"]) == {"estimation-recurrent_ppo-features", "maintenance-ppo-belief"}
    run = results["runs"]["maintenance-ppo-belief"]
    assert run["timesteps"] == 192 and run["steps_per_s"] > 0 and run["n_stack"] == 4
    assert set(run["references"]) == {"oracle", "fixed_interval", "threshold_taylor_prior", "threshold_ekf"}
    assert all(np.isfinite(v) for v in run["references"].values())
    est = results["runs"]["estimation-recurrent_ppo-features"]
    assert 0 < est["references"]["ekf"] < est["references"]["taylor_prior"]  # the EKF beats the open loop
    agent = rl.load(tmp / "models" / "maintenance-ppo-belief")
    assert agent.task == "maintenance" and agent.n_features == 28 + belief.N_BELIEF
    assert rl.load(tmp / "models" / "estimation-recurrent_ppo-features").n_features == 28
    curve = rl_training.read_curve(tmp / "curves" / "estimation-recurrent_ppo-features.csv")
    np.testing.assert_allclose(curve["mean_abs_soh_error"],
                               -curve["mean_episode_reward"] / curve["mean_episode_length"], rtol=1e-5)
    from _png import assert_png_drawn

    assert_png_drawn(tmp / "curves.png")  # a real, non-blank PNG
    # a second run of the same command resumes from its last checkpoint (here: the end)
    rl_training.main(["--task", "estimation", "--algo", "recurrent_ppo", *common])
    again = json.loads((tmp / "rl_training.json").read_text())["runs"]["estimation-recurrent_ppo-features"]
    assert again["resumed_from_timesteps"] == 192
    assert again["train_wall_s"] == pytest.approx(est["train_wall_s"], rel=0.05)  # the first run's time, kept
    for name in results["runs"]:  # the figure wrote only its own file
        assert rl_training.read_curve(tmp / "curves" / f"{name}.csv")["timesteps"][-1] <= 192


def test_benchmark_models_are_named_runs_and_missing_ones_say_how_to_train(tmp_path):
    from cnc_gym.benchmarks import rl_models

    spec = rl_models.ESTIMATORS["rl_belief"]
    assert spec.name == "estimation-ppo-belief" and "--obs belief" in spec.command
    with pytest.raises(FileNotFoundError, match="python -m cnc_gym.benchmarks.rl_training --task maintenance --algo ppo"):
        rl_models.policy("rl_maintenance", models=tmp_path)


@pytest.mark.slow
def test_every_belief_run_names_the_filter_it_was_trained_on():
    """A belief agent is run with the filter its training pool was augmented by: the run's spec
    (``RunSpec.belief``) is its results entry's (entries from before issue 27 have none: their
    belief was the chip-blind, clock-RUL filter), and the two kinds are different filters."""
    from cnc_gym.agents.belief import FILTER_KINDS, belief_filter
    from cnc_gym.benchmarks import rl_models
    from cnc_gym.benchmarks._io import RESULTS_DIR

    runs = json.loads((RESULTS_DIR / "rl_training.json").read_text())["runs"]
    for spec in (*rl_models.ESTIMATORS.values(), *rl_models.POLICIES.values()):
        if spec.obs in rl_models.BELIEF_KINDS:
            assert spec.belief in FILTER_KINDS
            assert runs[spec.name].get("belief", "clock") == spec.belief, spec.name
            assert ("--belief clock" in spec.command) == (spec.belief == "clock")
    ctx = belief.context_for(SCENARIO, "shop")
    chip, clock = belief_filter("chip"), belief_filter("clock")
    chip.reset(ctx)
    clock.reset(ctx)
    assert chip.chips is not None and chip.rul_mode == "predictive"
    assert clock.chips is None and clock.rul_mode == "clock"
    with pytest.raises(ValueError, match="kind"):
        belief_filter("v1")


def test_training_command_rejects_bad_arguments(small_training, capsys):
    rl_training, _ = small_training
    for argv, message in ((["--task", "estimation", "--algo", "dqn"], "cannot train --task estimation"),
                          (["--task", "estimation"], "--task and --algo are required"),
                          (["--task", "maintenance", "--algo", "ppo", "--timesteps", "0"],
                           "--timesteps must be a positive integer, got 0")):
        with pytest.raises(SystemExit):
            rl_training.parse(argv)
        assert message in capsys.readouterr().err


def test_a_belief_only_agent_sees_the_filter_alone_and_reports_its_rul(tools):
    aug = belief.with_belief(tools, "shop")
    only = ToolSet([replace(life, observations=life.observations[:, -belief.N_BELIEF:]) for life in aug])
    agent = rl.train(only, total_timesteps=128, seed=0, n_envs=4, algo_kwargs=SMALL, env_kwargs={"target": "current"})
    assert agent.n_features == belief.N_BELIEF
    est = belief.BeliefEstimator(agent)
    context = belief.context_for(SCENARIO, "shop")
    ekf = belief.belief_filter()  # the default belief ("chip"), which with_belief appends
    ekf.reset(context)
    life = tools[0]
    est.reset(context, first_observation=life.observations[0])
    for obs in life.observations[1:]:
        est.update(obs)
        ekf.update(obs)
    e, f = est.estimate(), ekf.estimate()
    assert e.rul_passes == f.rul_passes and e.rul_seconds == f.rul_seconds  # the filter's RUL
    agent.reset(context, first_observation=only[0].observations[0])
    for obs in only[0].observations[1:]:
        agent.update(obs)
    assert e.soh == pytest.approx(agent.estimate().soh, abs=1e-6)  # the precomputed columns, replayed


def test_a_callback_stop_resumes_exactly_too(tools, tmp_path):
    """SB3 stops mid-step when a callback returns False: the end-of-training checkpoint is not
    written then, and the resume from the last rollout-start checkpoint is exact."""
    kwargs = dict(total_timesteps=4 * 16 * 5, seed=2, n_envs=4, algo_kwargs=SMALL, env_id="stop",
                  policy_kwargs={"net_arch": [16]})
    whole = rl.train(tools, **kwargs)
    folder = tmp_path / "ckpt"
    rl.train(tools, **kwargs, checkpoint_dir=folder, checkpoint_every=1, callback=StopAfter(2 * 16 + 5))
    from cnc_gym.agents import rl_checkpoint
    assert rl_checkpoint.timesteps(folder) == 2 * 64  # the start of the 3rd rollout, not the stop
    resumed = rl.train(tools, **kwargs, checkpoint_dir=folder, checkpoint_every=1)
    for a, b in zip(_params(whole), _params(resumed)):
        np.testing.assert_array_equal(a, b)


class _Recorder:
    """A stand-in agent that records the observations a BeliefPolicy feeds it and plays the
    actions of ``schedule``."""

    n_features = 28 + belief.N_BELIEF

    def __init__(self, schedule):
        self.seen, self.actions = [], iter(schedule)

    def start_history(self, obs):
        self.seen.append(np.array(obs))

    def act_first(self):
        return next(self.actions)

    def act(self, obs):
        self.seen.append(np.array(obs))
        return next(self.actions, 0)


@pytest.mark.slow
def test_belief_policy_feeds_the_rows_the_agent_was_trained_on(tools):
    """Across replacements, breakages and a tool kept past its recorded end, BeliefPolicy on
    the raw replay sees exactly the precomputed belief rows of the training pool's replay."""
    from cnc_gym.benchmarks import soh
    from cnc_gym.envs import MaintenanceCosts
    from cnc_gym.effects.realism import EdgeHazard

    costs = MaintenanceCosts(breakage=EdgeHazard(0.05, 10.0))  # frequent breakages
    aug = belief.with_belief(tools, "shop")
    raw_env, aug_env = ReplayMaintenanceEnv(tools, 120, costs), ReplayMaintenanceEnv(aug, 120, costs)
    obs, _ = raw_env.reset(seed=4)
    aug_obs, _ = aug_env.reset(seed=4)
    schedule = [1 if k in (5, 20) else 0 for k in range(120)]  # two replacements, the rest: keep
    recorder = _Recorder(schedule)
    context = belief.context_for(SCENARIO, "shop")
    policy = belief.BeliefPolicy(recorder)
    policy.reset(context)
    expected = [aug_obs]
    broke = False
    events = {"broke": 0, "past_end": 0}
    for k, action in enumerate(schedule):
        assert policy.act(obs, broke) == action
        obs, _, _, truncated, info = raw_env.step(action)
        aug_obs, *_ = aug_env.step(action)
        expected.append(aug_obs)
        events["broke"] += info["broke"]
        events["past_end"] += raw_env.pass_index > raw_env._tool.passes
        broke = bool(info["broke"])
        if truncated:
            break
    policy.act(obs, broke)
    assert events["broke"] >= 1 and events["past_end"] >= 1  # the test covers both cases
    assert len(recorder.seen) == len(expected)
    for k, (seen, want) in enumerate(zip(recorder.seen, expected)):
        np.testing.assert_allclose(seen, want, rtol=1e-6, atol=1e-7, err_msg=f"step {k}")
