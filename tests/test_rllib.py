"""RLlib smoke tests (docs/rllib.md): one PPO iteration on a tiny batch, with a remote env
runner, on both envs.

RLlib's env runners are separate processes that never ``import cnc_gym``, so a plain
``"CNCMill-v0"`` is unknown there (``NameNotFound`` in the worker, then an ``IndexError`` in
the driver); gymnasium's ``"module:id"`` form, ``"cnc_gym:CNCMill-v0"``, imports the package
in every process that makes the env. ``ray.tune.register_env`` under the plain name is the
other way. Skipped unless RLlib is installed (``pip install -e ".[ray,agents]"``), whose
``ray[rllib]`` pins gymnasium (1.2.2 for Ray 2.60-2.61): these tests run on that version.
"""

import importlib.metadata
import math

import gymnasium as gym
import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("ray.rllib")

from packaging.requirements import Requirement  # noqa: E402  (a dependency of Ray)
from ray.rllib.algorithms.ppo import PPOConfig  # noqa: E402
from ray.rllib.core import DEFAULT_MODULE_ID  # noqa: E402
from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, LEARNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME  # noqa: E402
from ray.tune.registry import register_env  # noqa: E402

#: steel-slot at 1 kHz physics (a step ~5 ms) with tools that last 7-12 passes: episodes end
#: within the 32-step batch.
FAST = dict(scenario="steel-slot", sample_rate=1000.0, wear_scale=40.0, pass_budget=16)
#: A short shift of the maintenance task (it truncates itself there).
MAINTENANCE = dict(scenario="steel-slot", sample_rate=1000.0, wear_scale=40.0, shift_passes=16)
#: The learner stats that must come back finite.
LOSSES = ("total_loss", "policy_loss", "vf_loss", "entropy")


@pytest.fixture(scope="module")
def ray_session():
    """A small local Ray (2 CPUs: the driver's learner and one remote env runner)."""
    owned = not ray.is_initialized()
    if owned:
        ray.init(num_cpus=2, include_dashboard=False)
    yield
    if owned:
        ray.shutdown()


def ppo_config(env, env_config: dict, num_env_runners: int = 1, **env_runners) -> PPOConfig:
    """PPO with one remote env runner by default (a separate process: the one that must find
    the env), a 32-step batch, 2 minibatches, 1 epoch and a small network."""
    return (PPOConfig()
            .environment(env, env_config=env_config)
            .env_runners(num_env_runners=num_env_runners, **env_runners)
            .training(train_batch_size_per_learner=32, minibatch_size=16, num_epochs=1)
            .rl_module(model_config={"fcnet_hiddens": [32, 32]})
            .debugging(seed=0))


def train_once(config: PPOConfig) -> dict:
    """One ``train()`` of ``config``'s algorithm; the algorithm is stopped afterwards."""
    algo = config.build_algo()
    try:
        return algo.train()
    finally:
        algo.stop()


def assert_trained(result: dict) -> None:
    sampled = result[ENV_RUNNER_RESULTS][NUM_ENV_STEPS_SAMPLED_LIFETIME]
    assert sampled > 0
    stats = result[LEARNER_RESULTS][DEFAULT_MODULE_ID]
    for key in LOSSES:
        assert math.isfinite(stats[key]), (key, stats[key])


@pytest.mark.slow
@pytest.mark.parametrize("env_id, env_config", [("cnc_gym:CNCMill-v0", FAST),
                                                ("cnc_gym:CNCMillMaintenance-v0", MAINTENANCE)],
                         ids=["CNCMill-v0", "CNCMillMaintenance-v0"])
def test_ppo_one_iteration_with_the_module_form(ray_session, env_id, env_config):
    result = train_once(ppo_config(env_id, env_config))
    assert_trained(result)
    assert result[ENV_RUNNER_RESULTS]["num_episodes_lifetime"] > 0  # tools ended within the batch


@pytest.mark.slow
def test_register_env_makes_the_plain_id_work(ray_session):
    # RLlib looks the name up in its own registry (shared with the workers through Ray) before
    # gymnasium's; the creator imports cnc_gym in the worker that calls it
    def creator(config):
        import cnc_gym  # noqa: F401  (registers the envs in this process)

        return gym.make("CNCMill-v0", **config)

    register_env("CNCMill-v0", creator)
    assert_trained(train_once(ppo_config("CNCMill-v0", FAST)))


@pytest.mark.slow
def test_ppo_on_the_native_vector_env(ray_session):
    # gymnasium's vector_entry_point mode: the env runner steps cnc-gym's batched
    # CNCMillingVectorEnv (2 machines) instead of a SyncVectorEnv of single envs; the local
    # env runner (in this process) is enough here, the remote ones are tested above
    config = ppo_config("cnc_gym:CNCMill-v0", FAST, num_env_runners=0, num_envs_per_env_runner=2,
                        gym_env_vectorize_mode="vector_entry_point")
    assert_trained(train_once(config))


def test_gymnasium_is_the_version_ray_rllib_pins():
    pins = [Requirement(r) for r in importlib.metadata.requires("ray") or []]
    pins = [r for r in pins if r.name == "gymnasium" and r.marker is not None
            and r.marker.evaluate({"extra": "rllib"})]
    assert pins, "ray[rllib] names no gymnasium requirement"
    assert pins[0].specifier.contains(gym.__version__), (gym.__version__, str(pins[0].specifier))
