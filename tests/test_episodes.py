"""Recorded tool lives and the replay envs: exact replays of the live env, atomic files."""

import gymnasium as gym
import numpy as np
import pytest

from cnc_gym.machine.features import DEFAULT_LAYOUT
from gymnasium.utils.env_checker import check_env

import cnc_gym  # noqa: F401
from cnc_gym.agents.episodes import ReplayEstimationEnv, ReplayMaintenanceEnv, ToolLife, ToolSet, record_tools
from cnc_gym.envs import DEFAULT_COSTS, estimation_reward, soh_from_action

FAST = dict(wear_scale=4.0, sample_rate=1000.0)


@pytest.fixture(scope="module")
def tools():
    return record_tools("nasa-steel", 2, seed=7, num_envs=2, **FAST)


def test_a_recorded_life_is_the_live_episode(tools):
    env = gym.make("CNCMill-v0", scenario="nasa-steel", **FAST)
    lives = {}
    for k in range(2):  # sub-env k of the vector env is the single env seeded 7 + k
        obs, info = env.reset(seed=7 + k)
        rows, vbs = [obs], [info["vb"]]
        while True:
            obs, _, term, trunc, info = env.step(np.zeros(1, np.float32))
            rows.append(obs)
            vbs.append(info["vb"])
            if term or trunc:
                break
        lives[len(rows)] = (np.stack(rows), np.array(vbs))
    for tool in tools:
        obs, vb = lives[tool.passes + 1]
        np.testing.assert_array_equal(tool.observations, obs)
        np.testing.assert_array_equal(tool.vb, vb)
        assert tool.vb[-1] >= tool.vb_limit > tool.vb[-2]


def test_toolset_round_trips_without_pickle(tools, tmp_path):
    path = tools.save(tmp_path / "sub" / "tools.npz")
    back = ToolSet.load(path)
    assert len(back) == len(tools) and list(tmp_path.joinpath("sub").iterdir()) == [path]
    for a, b in zip(tools, back):
        np.testing.assert_array_equal(a.observations, b.observations)
        np.testing.assert_array_equal(a.vb, b.vb)
        assert (a.scenario, a.vb_limit, a.rate_multiplier) == (b.scenario, b.vb_limit, b.rate_multiplier)
    with pytest.raises(ValueError, match="at least one"):
        ToolSet([])


def test_replay_estimation_env_is_a_gymnasium_env_with_the_live_reward(tools):
    env = ReplayEstimationEnv(tools)
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=0)
    tool = env._tool
    np.testing.assert_array_equal(obs, tool.observations[0])
    for t in range(1, tool.passes + 1):
        obs, reward, term, trunc, info = env.step(np.array([0.2], np.float32))
        assert reward == estimation_reward(soh_from_action(np.array([0.2], np.float32)), tool.soh[t])
    assert term and not trunc
    with pytest.raises(TypeError, match="ToolSet"):
        ReplayEstimationEnv([tool])


def _linear_tool(passes: int, limit: float = 0.3e-3) -> ToolLife:
    vb = np.linspace(0.0, limit * passes / (passes - 0.5), passes + 1)  # crosses the limit in the last pass
    obs = np.zeros((passes + 1, DEFAULT_LAYOUT.size), np.float32)
    obs[:, 19] = np.arange(passes + 1)
    return ToolLife("steel-slot", obs, vb, 1 - vb / limit, limit, 1.0)


def test_replay_maintenance_rewards_follow_the_live_rules():
    from gymnasium.utils import seeding

    tools = ToolSet([_linear_tool(10)])
    env = ReplayMaintenanceEnv(tools, shift_passes=40)
    check_env(env, skip_render_check=True)
    env.reset(seed=3)
    rng = seeding.np_random(3)[0]
    breakage = np.random.default_rng(int(rng.integers(2**63)))  # the breakage stream, seeded first
    rng.integers(1)  # the reset's draw of the first tool
    t, total, expected = 0, 0.0, 0.0
    for step in range(40):
        action = int(step % 13 == 12)  # replace now and then, else run past the recorded end
        if not action:  # the tool in the spindle before the pass
            assert env.wear_ratio() == pytest.approx(t / 9.5)
        if action:
            expected -= DEFAULT_COSTS.tool_cost
            rng.integers(1)
            t = 0
        t += 1
        ratio = t / 9.5 if t <= 10 else (10 + (t - 10)) / 9.5  # linear, extrapolated by the last pass
        reward_k, broke = DEFAULT_COSTS.pass_outcome(ratio, breakage)
        expected += reward_k
        _, reward, term, trunc, info = env.step(action)
        total += reward
        assert env.shift_step == step + 1
        assert info["scrap"] == (ratio >= 1.0 or broke) and not term and trunc == (step == 39)
        if broke:
            rng.integers(1)
            t = 0
    assert total == pytest.approx(expected)


def _breakage_steps(env, actions, seed):
    env.reset(seed=seed)
    return [env.step(a)[4]["broke"] for a in actions]


def test_replay_maintenance_breakage_uses_common_random_numbers():
    """Step s compares the same uniform with the hazard under every policy: a tool run to a
    wear ratio of 2 (hazard 0.2 % x e^10 = 44 % per pass) breaks on the steps whose draw is
    below the hazard, so where two action sequences hold the same wear ratio at a step they
    break (or not) together, whatever came before -- and get_state / set_state carry the
    stream, so a restored env draws what the original does."""
    tools = ToolSet([_linear_tool(10), _linear_tool(10)])
    env = ReplayMaintenanceEnv(tools, shift_passes=200)
    uniforms = np.random.default_rng(int(np.random.default_rng(11).integers(2**63))).uniform(size=200)
    never = [0] * 200
    hazard = []
    env.reset(seed=11)
    for a in never:
        before = env.pass_index
        _, _, _, _, info = env.step(a)
        hazard.append(float(DEFAULT_COSTS.breakage.probability((before + 1) / 9.5)))  # linear wear, 1/9.5 a pass
        assert info["broke"] == bool(uniforms[len(hazard) - 1] < hazard[-1])
    assert sum(u < h for u, h in zip(uniforms, hazard)) >= 5  # the test sees breakages
    # a sequence that replaces every 5 passes breaks where the same uniforms are below its hazard
    every5 = [int(s % 5 == 4) for s in range(200)]
    brk5 = _breakage_steps(env, every5, 11)
    ages = [(s % 5) + 1 for s in range(200)]  # a replacement before pass 5, 10, ...: ages 1..5 (none breaks)
    assert brk5 == [bool(u < DEFAULT_COSTS.breakage.probability(a / 9.5)) for u, a in zip(uniforms, ages)]
    # ... and one that does so for 100 steps, then runs its tools out, breaks as it did there
    mixed = every5[:100] + never[:100]
    brk_mixed = _breakage_steps(env, mixed, 11)
    assert brk_mixed[:100] == brk5[:100]
    # restoring the state mid-shift draws the same breakages from there on
    env.reset(seed=11)
    for a in mixed[:120]:
        env.step(a)
    state = env.get_state()
    tail = [env.step(a)[4]["broke"] for a in mixed[120:]]
    other = ReplayMaintenanceEnv(tools, shift_passes=200)
    other.reset(seed=99)
    other.set_state(state)
    assert [other.step(a)[4]["broke"] for a in mixed[120:]] == tail == brk_mixed[120:]


def test_tool_life_refuses_an_empty_or_ragged_life():
    with pytest.raises(ValueError, match="observations"):
        ToolLife("steel-slot", np.zeros((1, 20), np.float32), np.zeros(1), np.ones(1), 3e-4, 1.0)
    with pytest.raises(ValueError, match="vb"):
        ToolLife("steel-slot", np.zeros((3, 20), np.float32), np.zeros(2), np.ones(3), 3e-4, 1.0)


def test_a_tool_set_keeps_the_draws_of_its_lives(tmp_path):
    """The clairvoyant reference's knowledge survives a save / load (no pickle)."""
    tools = record_tools("nasa-steel", 1, 77, num_envs=1, realism="shop")
    life = tools[0]
    assert life.draws["part_strength"].shape == (life.passes,) and len(life.draws["edge_factors"]) == 4
    back = ToolSet.load(tools.save(tmp_path / "t.npz"))[0]
    for name, value in life.draws.items():
        if value is None:
            assert back.draws[name] is None
        else:
            np.testing.assert_array_equal(np.asarray(back.draws[name], dtype=float), np.asarray(value, dtype=float))
