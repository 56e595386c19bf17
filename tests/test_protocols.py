"""The method interfaces (cnc_gym.agents.protocols) and features read by name."""

import gymnasium as gym
import numpy as np
import pytest

import cnc_gym  # noqa: F401
from cnc_gym.agents.baselines import EstimatorContext, FixedIntervalPolicy, TaylorPrior, ThresholdPolicy
from cnc_gym.agents.ekf import WearEKF
from cnc_gym.agents.protocols import Estimator, MaintenancePolicy, check_estimator, check_policy
from cnc_gym.machine.features import DEFAULT_LAYOUT

FOUR = ("torque", "speed", "current", "power")


def _life(channels, passes=4, seed=3):
    env = gym.make("CNCMill-v0", scenario="steel-slot", channels=channels, wear_scale=20.0)
    obs, _ = env.reset(seed=seed)
    rows = [obs]
    for _ in range(passes):
        obs, *_ = env.step(np.zeros(1, np.float32))
        rows.append(obs)
    return env, np.array(rows)


@pytest.mark.parametrize("make", [WearEKF, TaylorPrior])
def test_shipped_estimators_read_features_by_name(make):
    """With a fourth channel the observation's positions move (power's statistics come before
    the conditions); the estimators read the same features by name and give the same numbers
    as on the default-layout observation of the same passes."""
    env, rows = _life(FOUR)
    context = EstimatorContext.from_env(env)
    assert context.layout.channels == FOUR and context.layout.size > DEFAULT_LAYOUT.size
    assert context.layout.index("cutting_time") != DEFAULT_LAYOUT.index("cutting_time")
    default_rows = rows[:, [context.layout.index(n) for n in DEFAULT_LAYOUT.names]]
    default = EstimatorContext.from_scenario(context.scenario, context.realism)
    estimates = []
    for ctx, obs in ((context, rows), (default, default_rows)):
        est = make()
        est.reset(ctx, first_observation=obs[0])
        for o in obs[1:]:
            est.update(o)
        estimates.append(est.estimate())
    wide, narrow = estimates
    assert np.isfinite(wide.vb) and 0 < wide.vb < 1e-3  # metres: a worn-in tool, not mm-scale nonsense
    assert wide.vb == pytest.approx(narrow.vb, rel=1e-9, abs=1e-12)
    assert wide.soh_std == pytest.approx(narrow.soh_std, rel=1e-9)
    with pytest.raises(ValueError, match="features"):  # a default-width observation under the wide layout
        est = make()
        est.reset(context)
        est.update(default_rows[1])


def test_a_layout_without_the_needed_features_is_refused_naming_them():
    env, _ = _life(("speed", "current"), passes=1)
    context = EstimatorContext.from_env(env)
    with pytest.raises(ValueError, match=r"torque\.mean.*torque\.tooth_energy"):
        WearEKF().reset(context)
    TaylorPrior().reset(context)  # the prior needs the cut time only


def test_shipped_methods_conform_to_the_protocols():
    for est in (TaylorPrior(), WearEKF(), WearEKF.v1()):
        check_estimator(est)
        assert isinstance(est, Estimator)
    for policy in (FixedIntervalPolicy(3), ThresholdPolicy(TaylorPrior(), 0.1)):
        check_policy(policy)
        assert isinstance(policy, MaintenancePolicy)

    class NoUpdate:
        def reset(self, context, first_observation=None): ...
        def estimate(self): ...

    class OldAct:
        def reset(self, context): ...
        def act(self, true_vb): ...

    with pytest.raises(TypeError, match="update"):
        check_estimator(NoUpdate())
    with pytest.raises(TypeError, match="act"):
        check_policy(OldAct())


@pytest.mark.slow
def test_every_shipped_method_conforms_and_declares_its_kind():
    from cnc_gym.agents.protocols import is_trainable
    from cnc_gym.benchmarks import soh_methods

    known = soh_methods.factories()
    for name in soh_methods.BUILTIN:
        obj = soh_methods.build(name, known)
        expected = "estimator" if name in soh_methods.BUILTIN_ESTIMATORS else "policy"
        assert soh_methods.kind(name, obj) == expected, name
        (check_estimator if expected == "estimator" else check_policy)(obj)
        assert is_trainable(obj) == (name == "supervised"), name
    with pytest.raises(ValueError, match="unknown.*--method"):
        soh_methods.build("nonesuch", known)


@pytest.mark.slow
def test_the_rl_estimators_read_their_features_by_name():
    """An RL model trained on the default layout, given a four-channel observation: the same
    estimates as on the default-layout rows of the same passes."""
    from cnc_gym.benchmarks import rl_models

    env, rows = _life(FOUR, passes=3)
    context = EstimatorContext.from_env(env)
    default_rows = rows[:, [context.layout.index(n) for n in DEFAULT_LAYOUT.names]]
    default = EstimatorContext.from_scenario(context.scenario, context.realism)
    for name in ("rl_stack", "rl_belief"):
        sohs = []
        for ctx, obs in ((context, rows), (default, default_rows)):
            est = rl_models.estimator(name)
            est.reset(ctx, first_observation=obs[0])
            for o in obs[1:]:
                est.update(o)
            sohs.append(est.estimate().soh)
        assert np.isfinite(sohs[0]) and sohs[0] == pytest.approx(sohs[1], abs=1e-6), name
    narrow = EstimatorContext.from_scenario(context.scenario, context.realism,
                                            __import__("cnc_gym.machine.features", fromlist=["layout"]).layout(("speed",)))
    with pytest.raises(ValueError, match=r"torque\.mean"):
        est = rl_models.estimator("rl_stack")
        est.reset(narrow, first_observation=np.zeros(narrow.layout.size, np.float32))
