"""The rl-zoo3 hyper-parameter files shipped in cnc_gym/hyperparams: they parse, name
registered cnc-gym envs with accepted env_kwargs and algorithm / policy pairs SB3 builds, and
``python -m rl_zoo3.train`` (ppo, ppo_lstm, dqn) and ``python -m rl_zoo3.enjoy`` run on them."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest

# not imported here: importing rl_zoo3 replaces gymnasium's TimeLimit in the whole process
# (rl_zoo3.gym_patches), which would change every other test module's envs (see zoo_algos)
for _name in ("rl_zoo3", "sb3_contrib"):
    if importlib.util.find_spec(_name) is None:
        pytest.skip(f"{_name} is not installed (the [zoo] extra)", allow_module_level=True)
yaml = pytest.importorskip("yaml")

import torch  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

import cnc_gym  # noqa: E402,F401  (registers the envs)
import cnc_gym.hyperparams as hp  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CNC_ENVS = ("CNCMill-v0", "CNCMillMaintenance-v0")
#: rl-zoo3's own keys (read by its ExperimentManager), not the algorithm's constructor's
ZOO_KEYS = {"n_envs", "n_timesteps", "normalize", "env_kwargs", "frame_stack", "env_wrapper",
            "vec_env_wrapper", "callback", "monitor_kwargs"}
#: One smoke run per shipped file: (algo, env id, hyper-parameter overrides of a tiny run).
RUNS = {
    "ppo": ("CNCMill-v0", ["n_steps:16", "batch_size:32", "n_epochs:1"]),  # 4 envs x 16 passes
    "ppo_lstm": ("CNCMill-v0", ["n_steps:16", "batch_size:32", "n_epochs:1"]),
    "dqn": ("CNCMillMaintenance-v0", ["learning_starts:32"]),  # 32 gradient steps
}
STEPS = 64


@pytest.fixture
def zoo_algos():
    """rl_zoo3's ALGOS. Importing rl_zoo3 swaps gymnasium's TimeLimit for its PatchedTimeLimit
    (which adds info["TimeLimit.truncated"]) process-wide; gymnasium's own is put back after
    each test (the patch is applied once, at the first import), so the other tests see the
    envs users get without rl-zoo3."""
    import gymnasium.envs.registration as registration
    import gymnasium.wrappers as wrappers
    import gymnasium.wrappers.common as common

    modules = (wrappers, common, registration)
    saved = [module.__dict__.get("TimeLimit") for module in modules]  # registration has none of its own
    from rl_zoo3 import ALGOS

    yield ALGOS
    for module, value in zip(modules, saved):
        if value is None:
            module.__dict__.pop("TimeLimit", None)
        else:
            module.TimeLimit = value


def _load(algo: str) -> dict:
    return yaml.safe_load(hp.path(algo).read_text())


def _entries():
    return [(algo, env_id) for algo in hp.ALGOS for env_id in _load(algo)]


def test_path_and_choices():
    shipped = {p.stem for p in Path(hp.__file__).parent.glob("*.yml")}
    assert shipped == set(hp.ALGOS) == set(RUNS)
    for algo in hp.ALGOS:
        assert hp.path(algo).is_file() and hp.path(algo).name == f"{algo}.yml"
    with pytest.raises(ValueError, match=r"'sac'.*ppo, ppo_lstm, dqn"):
        hp.path("sac")


@pytest.mark.parametrize("algo,env_id", _entries())
def test_hyperparams_build(algo, env_id, zoo_algos):
    ALGOS = zoo_algos
    params = dict(_load(algo)[env_id])
    assert env_id in CNC_ENVS and env_id in gym.registry
    assert algo in ALGOS
    assert params.get("normalize") and params["n_envs"] >= 1 and params["n_timesteps"] > 0
    env_kwargs = params["env_kwargs"]
    env = gym.make(env_id, **env_kwargs)  # the kwargs are the env's
    env.close()
    kwargs = {k: v for k, v in params.items() if k not in ZOO_KEYS}
    if isinstance(kwargs.get("policy_kwargs"), str):  # rl-zoo3 evals it, torch.nn as nn
        kwargs["policy_kwargs"] = eval(kwargs["policy_kwargs"], {"nn": torch.nn, "dict": dict})
    for key in ("buffer_size",):
        if key in kwargs:
            kwargs[key] = 1000  # the model's constructor checks the kwargs; no need for the full buffer
    venv = DummyVecEnv([lambda: gym.make(env_id, **env_kwargs)])
    # the algorithm accepts the policy, every hyper-parameter and the env's action space
    model = ALGOS[algo](env=venv, device="cpu", **kwargs)
    assert type(model).__name__ == {"ppo": "PPO", "ppo_lstm": "RecurrentPPO", "dqn": "DQN"}[algo]
    venv.close()


def _zoo(module: str, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return subprocess.run([sys.executable, "-m", module, *args, "--gym-packages", "cnc_gym", "--num-threads", "1"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def train(tmp_path_factory):
    """``train(algo)``: the log folder of a tiny ``rl_zoo3.train`` run of ``algo``'s file (run once)."""
    folders: dict = {}

    def run(algo: str) -> Path:
        if algo not in folders:
            env_id, overrides = RUNS[algo]
            folder = tmp_path_factory.mktemp(f"zoo-{algo}")
            out = _zoo("rl_zoo3.train", "--algo", algo, "--env", env_id, "--conf-file", str(hp.path(algo)),
                       "-n", str(STEPS), "--log-folder", str(folder), "--eval-freq", "-1", "--seed", "0",
                       "--verbose", "0", "--hyperparams", *overrides)
            assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
            folders[algo] = folder
        return folders[algo]

    return run


@pytest.mark.slow
@pytest.mark.parametrize("algo", list(RUNS))
def test_zoo_train(train, algo):
    env_id = RUNS[algo][0]
    run = train(algo) / algo / f"{env_id}_1"
    assert (run / f"{env_id}.zip").is_file()
    assert (run / env_id / "vecnormalize.pkl").is_file()  # normalize: the statistics enjoy reloads
    config = yaml.unsafe_load((run / env_id / "config.yml").read_text())  # rl-zoo3 writes an OrderedDict tag
    assert dict(dict(config)["env_kwargs"]) == _load(algo)[env_id]["env_kwargs"]


@pytest.mark.slow
def test_zoo_enjoy(train):
    folder = train("ppo")
    out = _zoo("rl_zoo3.enjoy", "--algo", "ppo", "--env", "CNCMill-v0", "-f", str(folder), "--exp-id", "1",
               "-n", "10", "--no-render", "--deterministic")
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Loading" in out.stdout


def test_importing_rl_zoo3_here_leaves_gymnasiums_time_limit_to_the_other_tests():
    """After this module's fixture, gym.make wraps in gymnasium's own TimeLimit again (no
    'TimeLimit.truncated' in info): rl-zoo3's patch must not leak into the rest of the suite."""
    from gymnasium.wrappers import TimeLimit

    env = gym.make("CNCMillMaintenance-v0", max_episode_steps=1, scenario="steel-slot", sample_rate=1000.0,
                   shift_passes=4)
    assert type(env) is TimeLimit and TimeLimit.__module__ == "gymnasium.wrappers.common"
    env.reset(seed=0)
    *_, truncated, info = env.step(0)
    assert truncated and "TimeLimit.truncated" not in info
