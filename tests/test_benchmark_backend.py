"""``cnc-gym benchmark --backend ray``: the same results as the local backend, on a local Ray
cluster this module starts (2 CPUs); and the clear errors without Ray or with a misplaced
``--address``. The Ray tests are skipped unless Ray is installed (``pip install -e ".[ray]"``)."""

import sys

import numpy as np
import pytest

from cnc_gym.benchmarks import soh

# one small shop track (no robustness profile: 7 more lives), the untrained methods and every
# maintenance policy: oracle, fixed_interval, threshold_<method> and the trained RL agents (loaded
# models, sent to the Ray workers in their save format)
TINY = soh.BenchmarkConfig(seeds=2, train_tools=1, test_tools=1, shifts=1, shift_passes=30,
                           methods=("taylor_prior", "clairvoyant", *soh.RL_POLICIES), robustness_tools=1,
                           robustness_scenario="nasa-steel",
                           tracks=(soh.TrackSpec("shop", "shop", ("nasa-steel",), ()),))


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")
    owned = not ray.is_initialized()
    if owned:
        ray.init(num_cpus=2, include_dashboard=False, logging_level="warning", log_to_driver=False)
    yield ray
    if owned:
        ray.shutdown()


def _numbers(results: dict):
    """The results less what may differ between runs (wall times, the machine, the backend),
    ``_examples`` as plain arrays."""
    if isinstance(results, dict):
        return {k: _numbers(v) for k, v in results.items()
                if not k.endswith("wall_time_s") and k not in ("machine", "backend")}
    if isinstance(results, (list, tuple)):
        return [_numbers(v) for v in results]
    if isinstance(results, soh.Track):
        return _numbers(vars(results))
    if hasattr(results, "observations"):  # a ToolLife
        return _numbers({"observations": results.observations, "vb": results.vb})
    return results


def _assert_same(a, b, path="results"):
    if isinstance(a, dict):
        assert list(a) == list(b), path
        for k in a:
            _assert_same(a[k], b[k], f"{path}/{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=path)
    elif isinstance(a, float) and np.isnan(a):
        assert isinstance(b, float) and np.isnan(b), path
    else:
        assert a == b, (path, a, b)


@pytest.mark.slow
def test_ray_gives_the_local_results(ray_cluster):
    local = soh.run(TINY, progress=False)
    on_ray = soh.run(TINY, progress=False, backend="ray")
    assert (local["backend"], on_ray["backend"]) == ("local", "ray")
    T = on_ray["tracks"]["shop"]
    assert T["seeds_completed"] == [0, 1]
    # ekf always runs (every method's paired reference)
    assert set(T["maintenance"]) == {"oracle", "fixed_interval", "threshold_taylor_prior", "threshold_ekf", *soh.RL_POLICIES}
    _assert_same(_numbers(local), _numbers(on_ray))


@pytest.mark.slow
def test_the_cli_runs_on_ray(ray_cluster, monkeypatch, tmp_path):
    import json

    monkeypatch.setattr(soh, "QUICK", TINY)  # --quick: the tiny sizes
    soh.main(["--backend", "ray", "--quick", "--seeds", "1", "--methods", "taylor_prior", "--no-progress",
              "--out", str(tmp_path)])
    written = json.loads((tmp_path / "soh.json").read_text())
    assert written["backend"] == "ray" and written["tracks"]["shop"]["seeds_completed"] == [0]


def test_ray_without_ray_says_how_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    with pytest.raises(ImportError, match=r'pip install "cnc-gym\[ray\]"'):
        soh.main(["--backend", "ray", "--quick", "--no-progress", "--out", str(tmp_path)])
    assert not (tmp_path / "soh.json").exists()  # refused before any work


def test_address_and_workers_are_for_ray_only(capsys, tmp_path):
    for flag, value in (("--address", "auto"), ("--workers", "2")):
        with pytest.raises(SystemExit) as stop:
            soh.main([flag, value, "--quick", "--no-progress", "--out", str(tmp_path)])
        assert stop.value.code == 2
        assert f"{flag} is only for --backend ray" in capsys.readouterr().err
    with pytest.raises(ValueError, match="address is only for backend 'ray'"):
        soh.run(TINY, progress=False, backend="local", address="auto")
    with pytest.raises(ValueError, match="backend must be one of"):
        soh.run(TINY, progress=False, backend="dask")


@pytest.mark.slow
def test_a_trained_agent_travels_any_number_of_times():
    """A Ray task's result goes on as the next task's argument: pickled twice, the same actions
    (an SB3 model pickled as it is fails the second time, on its training env's VecNormalize)."""
    import pickle

    from cnc_gym.agents.episodes import record_tools
    from cnc_gym.agents.rl import RLAgent, train

    tools = record_tools("nasa-steel", 1, 31_337, num_envs=1, realism="shop")
    agent = (train(tools, task="maintenance", total_timesteps=128, seed=0, n_envs=1,
                                    algo_kwargs={"n_steps": 64, "batch_size": 32}))
    again = pickle.loads(pickle.dumps(pickle.loads(pickle.dumps(agent))))
    obs = np.random.default_rng(0).normal(size=(20, agent.stacked_size)).astype(np.float32)
    assert isinstance(again, RLAgent) and again.task == "maintenance"
    np.testing.assert_array_equal(again.predict(obs), agent.predict(obs))
