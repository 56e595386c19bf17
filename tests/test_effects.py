"""Shop-floor effects as plug-ins (issue 23): a toy effect defined here, and nowhere else,
runs through the env, the native vector env, the observation bounds and ``info``; the
built-in effects keep their numbers (tests/test_realism.py, tests/test_compiled.py)."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pytest

import cnc_gym  # noqa: F401  (registers the envs)
from cnc_gym import effects
from cnc_gym.effects.base import Effect, EffectSpec
from cnc_gym.effects.realism import EFFECTS, Realism, ToolDraws, draw_tool, pass_draw_names, tool_draw_names

FAST = dict(scenario="steel-slot", sample_rate=1000.0, wear_scale=20.0)


@dataclass(frozen=True)
class ToyDrag(EffectSpec):
    """A per-tool drag torque [N m] on the spindle (a rubbing seal), drawn U(torque_range)."""

    enabled: bool = True
    torque_range: tuple = (0.2, 0.5)
    _ranges = ("torque_range",)
    _spreads = ("torque_range",)


class ToyDragEffect(Effect):
    name = "toy_drag"
    spec_type = ToyDrag
    tool_draws = {"toy_drag": 0.0}
    pass_draws = ("toy_drag_now",)

    def draw(self, spec, rng, channels):
        return {"toy_drag": float(rng.uniform(*spec.torque_range))}

    def state(self, n, flutes, channels):
        return {"toy_drag": np.zeros(n)}

    def new_tools(self, st, rows, draws):
        st.effects["toy_drag"][rows] = [d["toy_drag"] for d in draws]

    def restart(self, st, rows):
        pass  # a tool draw

    def drive_load(self, spec, st, load, omega, motor):
        return load + st.effects["toy_drag"][:, None]

    def pass_info(self, st):
        return {"toy_drag_now": float(st.effects["toy_drag"][0])}

    def bound_draws(self, spec):
        return {"toy_drag": spec.torque_range[1]}


@pytest.fixture
def toy():
    effect = effects.register(ToyDragEffect())
    yield Realism.off("toy").with_effect("toy_drag")
    effects.unregister(effect.name)


def _torque_mean(env, obs):
    return float(obs[env.unwrapped.feature_layout.index("torque.mean")])


def test_a_toy_effect_runs_through_the_env_its_info_and_its_bounds(toy):
    env = gym.make("CNCMill-v0", realism=toy, **FAST)
    plain = gym.make("CNCMill-v0", realism=Realism.off("toy"), **FAST)
    obs, info = env.reset(seed=5)
    ref, ref_info = plain.reset(seed=5)
    drag = info["scenario"]["toy_drag"]
    assert 0.2 <= drag <= 0.5 and info["scenario"]["toy_drag_enabled"] is True
    assert info["scenario"]["toy_drag_now"] == drag
    # a registered effect's draw is neutral where a realism does not have it (as a built-in's is when off)
    assert ref_info["scenario"]["toy_drag"] == 0.0 and "toy_drag_enabled" not in ref_info["scenario"]
    for _ in range(3):
        action = np.array([0.5], dtype=np.float32)
        obs, _, _, _, info = env.step(action)
        ref, *_ = plain.step(action)
        assert env.observation_space.contains(obs)
    # the same tool otherwise (the drag is drawn after the built-in draws, which are off):
    # the spindle torque carries the drag (within the sensor noise of the pass mean)
    assert _torque_mean(env, obs) - _torque_mean(plain, ref) == pytest.approx(drag, rel=0.05)
    # its corner of the bounds: the worst tool drags torque_range[1] more (times the bounds' margin)
    from cnc_gym.envs import BOUND_MARGIN

    k = env.unwrapped.feature_layout.index("torque.mean")
    grown = env.observation_space.high[k] - plain.observation_space.high[k]
    assert grown == pytest.approx(BOUND_MARGIN * 0.5, rel=0.05)


def test_a_toy_effect_in_the_vector_env_equals_sync(toy):
    kwargs = dict(FAST, realism=toy)
    sync = gym.make_vec("CNCMill-v0", num_envs=2, vectorization_mode="sync", **kwargs)
    native = gym.make_vec("CNCMill-v0", num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    (o1, i1), (o2, i2) = sync.reset(seed=11), native.reset(seed=11)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(i1["scenario"]["toy_drag"], i2["scenario"]["toy_drag"])
    assert len(set(i2["scenario"]["toy_drag"].tolist())) == 2  # each sub-env its own tool
    for _ in range(2):
        act = np.array([[0.1], [0.9]], dtype=np.float32)
        a, b = sync.step(act), native.step(act)
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])


def test_a_toy_effect_declares_its_draws_to_the_recorder_and_the_truth(toy):
    assert "toy_drag" in tool_draw_names() and "toy_drag_now" in pass_draw_names()
    tool = draw_tool(toy, np.random.default_rng(0), ("torque", "speed", "current"))
    assert 0.2 <= tool.toy_drag <= 0.5 and tool.runout == (0.0, 0.0)  # the built-ins are off: neutral
    assert ToolDraws.from_info(tool.as_info()) == tool  # a recorded life gives the tool back
    with pytest.raises(ValueError, match="no registered effect draws"):
        ToolDraws(not_a_draw=1.0)


def test_effects_are_checked_by_name_and_kind(toy):
    with pytest.raises(ValueError, match="already registered"):
        effects.register(ToyDragEffect())
    with pytest.raises(ValueError, match=r"no effect named 'nope'"):
        Realism().with_effect("nope")
    with pytest.raises(ValueError, match="toy_drag must be a ToyDrag"):
        Realism().with_effect("toy_drag", effects.Runout())
    with pytest.raises(ValueError, match="built-in effect"):
        Realism().with_effect("runout")
    with pytest.raises(ValueError, match="torque_range must have low <= high"):
        ToyDrag(torque_range=(0.5, 0.2))


def test_the_built_in_effects_are_registered_in_their_order():
    assert tuple(effects.registered())[:7] == EFFECTS == ("runout", "edge_spread", "material", "thermal", "sensors",
                                                          "wear_shape", "chipping")
    assert Realism().specs() == {name: getattr(Realism(), name) for name in EFFECTS}
    # the tool draws, in their draw order (the draws of cnc-gym 0.3's tools, in that order)
    assert list(ToolDraws().as_info()) == ["runout_offset", "runout_phase", "edge_factors", "wear_shape",
                                           "thermal_rise", "thermal_tau", "sensor_gain", "sensor_offset"]


class PassCounter(Effect):
    """A plug-in with per-channel state by channel name, the default new-tool and restart
    (every state field back to its reset value) and no draws."""

    name = "toy_counter"
    spec_type = ToyDrag  # any spec: the switch is all it reads
    pass_draws = ("torque_passes",)

    def state(self, n, flutes, channels):
        return {"toy_counts": np.zeros((n, len(channels))),
                "toy_weights": np.array([[1.0 if c == "torque" else 0.0 for c in channels]] * n)}

    def after_pass(self, spec, st, rngs, duration):
        st.effects["toy_counts"] += st.effects["toy_weights"]

    def pass_info(self, st):
        return {"torque_passes": float(st.effects["toy_counts"][0].sum())}


def test_a_plug_in_with_per_channel_state_restarts_with_its_reset_values():
    effects.register(PassCounter())
    try:
        env = gym.make("CNCMill-v0", realism=Realism.off().with_effect("toy_counter"), **FAST)
        env.reset(seed=0)
        for k in range(1, 3):
            *_, info = env.step(np.array([0.0], dtype=np.float32))
            assert info["scenario"]["torque_passes"] == k
        _, info = env.reset(seed=1)  # a new tool: the default restart, by channel name
        assert info["scenario"]["torque_passes"] == 0
        np.testing.assert_array_equal(env.unwrapped._core.sim.sims[0].state.toy_weights, [[1.0, 0.0, 0.0]])
    finally:
        effects.unregister("toy_counter")


class Clash(Effect):
    name = "toy_clash"
    spec_type = ToyDrag

    def state(self, n, flutes, channels):
        return {"chips": np.zeros(n)}  # chipping's


def test_names_are_used_once(toy):
    with pytest.raises(ValueError, match=r"declares \['chips'\], names already used"):
        effects.register(type("PassClash", (Effect,), {"name": "toy_pass", "pass_draws": ("chips",)})())
    with pytest.raises(ValueError, match=r"declares \['job'\]"):
        effects.register(type("JobClash", (Effect,), {"name": "toy_job", "pass_draws": ("job",)})())
    with pytest.raises(ValueError, match="built-in effect; only plug-ins"):
        effects.unregister("runout")
    effects.register(Clash())
    try:
        with pytest.raises(ValueError, match="declares state 'chips', already a state"):
            gym.make("CNCMill-v0", realism=Realism.off().with_effect("toy_clash"), **FAST)
    finally:
        effects.unregister("toy_clash")


def test_a_realism_refuses_a_plug_in_this_process_does_not_have(toy):
    """A realism carries its plug-ins' parameters, not their code: where the effect is not
    registered (a worker that did not import its module) it says so instead of dropping it."""
    effects.unregister("toy_drag")
    try:
        with pytest.raises(ValueError, match=r"no effect named 'toy_drag'"):
            toy.specs()
    finally:
        effects.register(ToyDragEffect())
    later = ToolDraws()  # made with the plug-in registered
    assert later == ToolDraws(toy_drag=0.0) and hash(later) == hash(ToolDraws())  # neutral draws are not stored
    assert Realism().with_effect("toy_drag") == Realism().with_effect("toy_drag", ToyDrag())
