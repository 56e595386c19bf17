"""cnc-gym dataset --format minari (cnc_gym/datasets/minari_export.py): a round trip through
Minari's datasets directory, exact reproduction from the seed, the recovered env, refusals."""

import numpy as np
import pytest

minari = pytest.importorskip("minari")
pytest.importorskip("filterpy")  # the default behaviour policy's EKF

import gymnasium as gym  # noqa: E402

import cnc_gym  # noqa: E402,F401  (registers the envs)
from cnc_gym.datasets import minari_export as mx  # noqa: E402
from cnc_gym.datasets.release import main  # noqa: E402

DATASET_ID = "cnc-gym/test-ekf-v0"
SHIFT = 12  # passes per shift: short episodes
EPSILON = 0.3  # enough random actions in 12 passes to replace tools (and restart the filter)


@pytest.fixture
def datasets_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    return tmp_path


def test_round_trip_reproduces_the_seed_and_the_env(datasets_dir):
    mx.export(DATASET_ID, episodes=2, seed=3, shift_passes=SHIFT, epsilon=EPSILON)
    ds = minari.load_dataset(DATASET_ID)
    assert ds.total_episodes == 2 and ds.total_steps == 2 * SHIFT
    assert (datasets_dir / DATASET_ID / "data").is_dir()
    meta = ds.storage.metadata
    assert meta["algorithm_name"] == "ekf-threshold"
    assert meta["author"] and meta["code_permalink"] and "ekf-threshold" in meta["description"]
    assert meta["cnc_gym"]["policy_params"] == {"estimator": "WearEKF", "threshold": mx.DEFAULT_THRESHOLD,
                                                "epsilon": EPSILON}
    kwargs = {"scenario": "steel-slot", "realism": "shop", "shift_passes": SHIFT}
    env = gym.make(mx.ENV_ID, **kwargs)
    policy = mx.make_policy("ekf-threshold", "steel-slot", "shop", epsilon=EPSILON)
    replaced = 0
    for i, ep in enumerate(ds.iterate_episodes()):  # a fresh rollout of the same seed and policy
        fresh = mx.rollout(env, policy, 3, i)
        assert ep.observations.shape == (SHIFT + 1, env.observation_space.shape[0])
        np.testing.assert_array_equal(ep.observations, fresh["observations"])
        np.testing.assert_array_equal(ep.actions, fresh["actions"])
        np.testing.assert_array_equal(ep.rewards, fresh["rewards"])
        np.testing.assert_array_equal(ep.truncations, fresh["truncations"])
        assert ep.truncations[-1] and not ep.terminations.any()
        np.testing.assert_array_equal(ep.infos["vb"], fresh["infos"]["vb"])
        assert next(ds.storage.get_episode_metadata([i]))["seed"] == mx.episode_seeds(3, i)[0] == fresh["env_seed"]
        replaced += int(ep.actions.sum())
    assert replaced > 0  # the replacement path (the filter's restart) is exercised
    recovered = ds.recover_environment()
    assert recovered.spec.id == mx.ENV_ID and recovered.spec.kwargs == kwargs
    assert recovered.unwrapped.shift_passes == SHIFT
    assert ds.recover_environment(eval_env=True).spec.kwargs == kwargs
    obs, _ = recovered.reset(seed=mx.episode_seeds(3, 0)[0])
    np.testing.assert_array_equal(obs, next(ds.iterate_episodes([0])).observations[0])


def test_an_existing_id_is_refused_unless_overwrite(datasets_dir):
    mx.export(DATASET_ID, episodes=1, seed=0, shift_passes=3, policy="random")
    with pytest.raises(FileExistsError, match="already exists.*--overwrite"):
        mx.export(DATASET_ID, episodes=1, seed=0, shift_passes=3, policy="random")
    mx.export(DATASET_ID, episodes=2, seed=1, shift_passes=3, policy="random", overwrite=True)
    ds = minari.load_dataset(DATASET_ID)
    assert ds.total_episodes == 2 and ds.storage.metadata["algorithm_name"] == "random"


def test_the_command_writes_and_refuses_the_other_formats_flags(datasets_dir, capsys):
    summary = main(["--format", "minari", "--minari-id", "cnc-gym/cli-v0", "--episodes", "1", "--shift-passes", "2",
                    "--policy", "random", "--seed", "5", "--no-progress"])
    assert summary["episodes"] == 1 and summary["steps"] == 2
    assert minari.load_dataset("cnc-gym/cli-v0").recover_environment().spec.kwargs["shift_passes"] == 2
    for argv, flag in ((["--format", "minari", "--minari-id", "cnc-gym/x-v0", "--tools", "3"], "--tools"),
                       (["--format", "minari", "--minari-id", "cnc-gym/x-v0", "--out", "d"], "--out"),
                       (["--out", "d", "--minari-id", "cnc-gym/x-v0"], "--minari-id"),
                       (["--out", "d", "--episodes", "2"], "--episodes"),
                       (["--format", "minari"], "--minari-id"),
                       (["--tools", "2"], "--out")):
        with pytest.raises(SystemExit):
            main(argv)
        assert flag in capsys.readouterr().err
