"""Offline-RL datasets of ``CNCMillMaintenance-v0`` in Minari's format.

``export("cnc-gym/NAME-v0", episodes=4, seed=0, scenario="steel-slot", realism="shop",
policy="ekf-threshold")`` (the command ``cnc-gym dataset --format minari --minari-id
cnc-gym/NAME-v0 [--episodes N] [--seed S] [--scenario ...] [--realism ...] [--policy ...]``)
runs ``episodes`` shifts of ``gym.make("CNCMillMaintenance-v0", scenario=..., realism=...
[, shift_passes=...])`` under a behaviour policy and writes them as a Minari dataset (arrow
storage) into Minari's datasets directory (``MINARI_DATASETS_PATH``, else
``~/.minari/datasets``). ``minari.load_dataset(id)`` reads it; ``dataset.recover_environment()``
makes the same env with the same kwargs (the dataset's env spec; also its ``eval_env``).
An existing id is refused unless ``overwrite=True`` (``--overwrite``), which replaces it only
once the new episodes are simulated.

Behaviour policies (``POLICIES``; ``algorithm_name`` in the metadata is the policy's name):

* ``ekf-threshold`` (default): ``cnc_gym.agents.baselines.ThresholdPolicy`` on the shipped wear
  EKF (``WearEKF``), given the env's nominal knowledge only (``EstimatorContext.from_env``: the
  scenario, the realism's published spreads, the feature layout; never ``info``'s truth): it
  replaces the tool when the lower end of the 90 % interval of the EKF's SOH after the next
  pass is at or below ``threshold`` (0.05; ``threshold_rule``, the benchmark's rule). It is
  told ``broke`` as the protocol says (the breakage the machine reports with an observation). With probability ``epsilon`` (0.01) per step the action is instead uniform over
  {0, 1}. The default is 0.01, not 0.1: a random replacement then comes every 200 passes on
  average, so most tools of a steel-slot shift (~290 passes of life) still reach the
  threshold; epsilon = 0.1 would replace every ~20 passes and the data would show the coin.
* ``random``: uniform over {0, 1} every step.

Reproducibility: episode i's env seed and policy seed are drawn from
``SeedSequence([seed, i])`` (``episode_seeds``), so the same arguments (and cnc-gym version,
pinned in ``requirements``) give the same observations, actions and rewards; ``rollout`` is
the loop that records them, so a fresh rollout of a seed reproduces an episode. Minari
records each episode's env seed.

Each step's ``infos`` hold the hidden truth for analysis (``INFO_KEYS``: ``vb`` [m], ``soh``,
``broke``, ``scrap``, ``tools_used``, ``pass_index``, ``cutting_time`` [s]); the policies never
read them. The metadata has ``algorithm_name``, ``author``, ``code_permalink`` (this module,
versioned), ``description`` and a ``cnc_gym`` entry (version, policy and its parameters, seed,
env kwargs). Measured (2 shared cores): 35-45 s wall per default episode (600 passes, EKF on;
4 episodes ~2.5 min), plus ~7 s of EKF calibration once per process; ~100 kB per episode.
Needs ``pip install "cnc-gym[minari]"`` (and filterpy, the EKF's). The
episodes go through ``minari.create_dataset_from_buffers`` (``DataCollector`` would need jax,
``minari[create]``); the agents (a higher layer) are imported inside the functions.
"""

from __future__ import annotations

import shutil
import time
import warnings

import numpy as np

ENV_ID = "CNCMillMaintenance-v0"
POLICIES = ("ekf-threshold", "random")
DEFAULT_POLICY = "ekf-threshold"
DEFAULT_EPISODES = 4
DEFAULT_THRESHOLD = 0.05
DEFAULT_EPSILON = 0.01
INFO_KEYS = ("vb", "soh", "broke", "scrap", "tools_used", "pass_index", "cutting_time")
AUTHOR = "the cnc-gym developers"
MINARI_INSTALL_HINT = 'pip install "cnc-gym[minari]"  (or: pip install "minari[arrow]>=0.5")'


def _minari():
    try:
        import minari
    except ImportError:
        raise ImportError(f"cnc-gym's Minari export needs minari, which is not installed: {MINARI_INSTALL_HINT}") from None
    return minari


# --------------------------------------------------------------------------- behaviour policies

class Behaviour:
    """A behaviour policy: a ``cnc_gym.agents.protocols.MaintenancePolicy`` (``policy``; None:
    always continue) whose action is replaced, with probability ``epsilon`` per step, by a
    uniform one (one draw every step, so the random stream does not depend on the policy).
    ``reset(context, rng)`` starts a shift; ``act(observation, broke)`` as the protocol's."""

    def __init__(self, name: str, policy=None, epsilon: float = DEFAULT_EPSILON, params: dict | None = None) -> None:
        if not np.isfinite(epsilon) or not 0 <= epsilon <= 1:
            raise ValueError(f"epsilon must lie in [0, 1], got {epsilon!r}")
        self.name, self.policy, self.epsilon = name, policy, float(epsilon)
        self._params = dict(params or {})

    def params(self) -> dict:
        return {**self._params, "epsilon": self.epsilon}

    def reset(self, context, rng: np.random.Generator) -> None:
        self.rng = rng
        if self.policy is not None:
            self.policy.reset(context)

    def act(self, observation, broke: bool) -> int:
        action = 0 if self.policy is None else int(self.policy.act(observation, broke))
        if self.rng.random() < self.epsilon:
            action = int(self.rng.integers(2))
        return action


def make_policy(name: str = DEFAULT_POLICY, scenario: str = "steel-slot", realism: str = "shop", *,
                threshold: float = DEFAULT_THRESHOLD, epsilon: float = DEFAULT_EPSILON) -> Behaviour:
    """Behaviour policy ``name`` (``POLICIES``; ``scenario`` and ``realism`` are the env's,
    whose nominal knowledge the rollout gives the policy)."""
    if name == "random":
        return Behaviour("random", None, 1.0)
    if name == "ekf-threshold":
        from cnc_gym.agents.baselines import ThresholdPolicy  # lazy: the agents are a higher layer
        from cnc_gym.agents.ekf import WearEKF

        return Behaviour("ekf-threshold", ThresholdPolicy(WearEKF(), threshold), epsilon,
                         {"estimator": "WearEKF", "threshold": float(threshold)})
    raise ValueError(f"policy must be one of {list(POLICIES)}, got {name!r}")


# --------------------------------------------------------------------------- episodes

def episode_seeds(seed: int, i: int) -> tuple[int, int]:
    """(env seed, policy seed) of episode ``i``: a function of (seed, i) only."""
    env_seed, policy_seed = np.random.SeedSequence([int(seed), int(i)]).generate_state(2, dtype=np.uint32)
    return int(env_seed), int(policy_seed)


def env_kwargs(scenario: str = "steel-slot", realism: str = "shop", shift_passes: int | None = None) -> dict:
    """The kwargs of ``gym.make(ENV_ID, ...)`` (and of the dataset's env spec)."""
    if not isinstance(scenario, str) or not isinstance(realism, str):
        raise ValueError(f"scenario and realism must be names, got {scenario!r}, {realism!r}")
    kwargs = {"scenario": scenario, "realism": realism}
    if shift_passes is not None:
        kwargs["shift_passes"] = int(shift_passes)
    return kwargs


def _info_row(info: dict) -> dict:
    return {k: info.get(k, False if k in ("broke", "scrap") else 0) for k in INFO_KEYS}


def rollout(env, policy, seed: int, i: int) -> dict:
    """Episode ``i`` of ``seed``: one shift of ``env`` under ``policy``. Returns
    ``observations`` (T + 1 rows, the reset one first), ``actions``, ``rewards``,
    ``terminations``, ``truncations`` (T each), ``infos`` (``INFO_KEYS``, T + 1 each) and the
    ``env_seed``."""
    from cnc_gym.agents.baselines import EstimatorContext  # lazy, as above

    env_seed, policy_seed = episode_seeds(seed, i)
    obs, info = env.reset(seed=env_seed)
    policy.reset(EstimatorContext.from_env(env), np.random.default_rng(policy_seed))
    observations, infos, actions, rewards, terms, truncs = [obs], [_info_row(info)], [], [], [], []
    broke = False
    while True:
        action = policy.act(obs, broke)
        obs, reward, terminated, truncated, info = env.step(action)
        broke = bool(info.get("broke", False))  # the machine reports its breakage with the observation
        observations.append(obs)
        infos.append(_info_row(info))
        actions.append(action)
        rewards.append(float(reward))
        terms.append(bool(terminated))
        truncs.append(bool(truncated))
        if terminated or truncated:
            break
    return {"observations": np.stack(observations).astype(np.float32), "actions": np.array(actions, dtype=np.int64),
            "rewards": np.array(rewards), "terminations": np.array(terms), "truncations": np.array(truncs),
            "infos": {k: np.array([row[k] for row in infos]) for k in INFO_KEYS}, "env_seed": env_seed}


# --------------------------------------------------------------------------- the dataset

def export(dataset_id: str, episodes: int = DEFAULT_EPISODES, seed: int = 0, scenario: str = "steel-slot",
           realism: str = "shop", policy: str = DEFAULT_POLICY, *, shift_passes: int | None = None,
           threshold: float = DEFAULT_THRESHOLD, epsilon: float = DEFAULT_EPSILON, overwrite: bool = False,
           author: str = AUTHOR, author_email: str | None = None, code_permalink: str | None = None,
           progress: bool = False):
    """Write the dataset of these arguments (module docstring) and return it (a
    ``minari.MinariDataset``). ``FileExistsError`` for an existing ``dataset_id`` unless
    ``overwrite``."""
    import gymnasium as gym

    import cnc_gym
    from cnc_gym._util.validation import positive_int

    minari = _minari()
    from minari.data_collector.episode_buffer import EpisodeBuffer
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.storage import get_dataset_path

    parse_dataset_id(dataset_id)  # a malformed id fails before any simulation
    episodes = positive_int("episodes", episodes)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    path = get_dataset_path(dataset_id)
    if path.exists() and not overwrite:
        raise FileExistsError(f"Minari dataset {dataset_id!r} already exists at {path}; choose another id "
                              f"(e.g. bump its -vN) or pass --overwrite (overwrite=True) to replace it")
    kwargs = env_kwargs(scenario, realism, shift_passes)
    behaviour = make_policy(policy, scenario, realism, threshold=threshold, epsilon=epsilon)
    env = gym.make(ENV_ID, **kwargs)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=episodes, desc="episodes", unit="shift")
    buffers = []
    for i in range(episodes):
        ep = rollout(env, behaviour, seed, i)
        buffers.append(EpisodeBuffer(id=i, seed=ep["env_seed"], observations=ep["observations"],
                                     actions=ep["actions"], rewards=ep["rewards"], terminations=ep["terminations"],
                                     truncations=ep["truncations"],
                                     infos={k: v.tolist() for k, v in ep["infos"].items()}))  # lists: minari 0.5.4 cannot read back 1-D arrays
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    if path.exists():  # overwrite: the old dataset goes only now that the new one is simulated
        shutil.rmtree(path)
    params = behaviour.params()
    flags = {"episodes": episodes, "seed": seed, "scenario": scenario, "realism": realism, "policy": behaviour.name,
             "shift-passes": shift_passes, **{k: v for k, v in params.items() if k != "estimator"}}
    description = (f"{episodes} shifts of {ENV_ID} ({', '.join(f'{k}={v!r}' for k, v in kwargs.items())}) under the "
                   f"behaviour policy {behaviour.name} ({', '.join(f'{k} {v}' for k, v in params.items()) or 'uniform'})"
                   f", seed {seed}; cnc-gym {cnc_gym.__version__}. infos: the hidden truth {', '.join(INFO_KEYS)} (not "
                   f"seen by the policy). Regenerate: cnc-gym dataset --format minari --minari-id {dataset_id} "
                   + " ".join(f"--{k} {v}" for k, v in flags.items() if v is not None) + ".")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*author_email.*is set to None")
        dataset = minari.create_dataset_from_buffers(
            dataset_id, buffers, env=env, eval_env=env.spec, algorithm_name=behaviour.name, author=author,
            author_email=author_email, description=description, data_format="arrow",
            code_permalink=code_permalink or f"cnc_gym/datasets/minari_export.py (cnc-gym {cnc_gym.__version__})",
            requirements=[f"cnc-gym=={cnc_gym.__version__}", "minari[arrow]>=0.5"])
    dataset.storage.update_metadata({"cnc_gym": {"version": cnc_gym.__version__, "env_id": ENV_ID,
                                                 "env_kwargs": kwargs, "policy": behaviour.name,
                                                 "policy_params": params, "seed": int(seed), "episodes": episodes}})
    env.close()
    return dataset


# --------------------------------------------------------------------------- command line

#: Options of ``cnc-gym dataset`` that only the Minari format takes (dest -> flag).
MINARI_OPTIONS = {"minari_id": "--minari-id", "episodes": "--episodes", "scenario": "--scenario",
                  "realism": "--realism", "policy": "--policy", "shift_passes": "--shift-passes",
                  "threshold": "--threshold", "epsilon": "--epsilon", "overwrite": "--overwrite",
                  "author_email": "--author-email", "code_permalink": "--code-permalink"}
#: Options that both formats take.
SHARED_OPTIONS = ("help", "format", "seed", "no_progress")


def parse_args(parser, argv):
    """``cnc-gym dataset``'s arguments: ``parser`` (the Parquet options, ``--format``) with the
    Minari options added; a flag of the other format is refused, naming it."""
    parquet = {a.dest: a.option_strings[0] for a in parser._actions if a.dest not in SHARED_OPTIONS}
    group = parser.add_argument_group("--format minari")
    group.add_argument("--minari-id", default=None, help="Minari dataset id, e.g. cnc-gym/NAME-v0 (required)")
    group.add_argument("--episodes", type=int, default=DEFAULT_EPISODES, help="shifts to record")
    group.add_argument("--scenario", default="steel-slot", help="the env's scenario")
    group.add_argument("--realism", default="shop", help="the env's realism: shop (default) or clean")
    group.add_argument("--policy", default=DEFAULT_POLICY, choices=POLICIES, help="behaviour policy")
    group.add_argument("--shift-passes", type=int, default=None, help="passes per shift (default the env's, 600)")
    group.add_argument("--threshold", type=float, default=DEFAULT_THRESHOLD, help="ekf-threshold's SOH threshold")
    group.add_argument("--epsilon", type=float, default=DEFAULT_EPSILON, help="ekf-threshold's random-action share")
    group.add_argument("--overwrite", action="store_true", help="replace an existing dataset of that id")
    group.add_argument("--author-email", default=None)
    group.add_argument("--code-permalink", default=None, help="link to the code version that made the dataset")
    args = parser.parse_args(argv)
    unset = object()  # which flags were given: a second parse with every default unset
    given = parser.parse_args(argv, namespace=type(args)(**{k: unset for k in vars(args)}))
    given = {k for k, v in vars(given).items() if v is not unset}
    other = parquet if args.format == "minari" else MINARI_OPTIONS
    for dest in sorted(given & set(other)):
        parser.error(f"{other[dest]} is not an option of --format {args.format}")
    required = {"parquet": ("out", "--out"), "minari": ("minari_id", "--minari-id")}[args.format]
    if getattr(args, required[0]) is None:
        parser.error(f"--format {args.format} needs {required[1]}")
    return args


def main_from_args(args) -> dict:
    """``cnc-gym dataset --format minari``: write the dataset, print and return a summary."""
    start = time.perf_counter()
    try:
        dataset = export(args.minari_id, episodes=args.episodes, seed=args.seed, scenario=args.scenario,
                         realism=args.realism, policy=args.policy, shift_passes=args.shift_passes,
                         threshold=args.threshold, epsilon=args.epsilon, overwrite=args.overwrite,
                         author_email=args.author_email, code_permalink=args.code_permalink,
                         progress=not args.no_progress)
    except FileExistsError as error:
        raise SystemExit(f"cnc-gym dataset: {error}") from None
    summary = {"dataset_id": args.minari_id, "path": str(_minari().storage.get_dataset_path(args.minari_id)),
               "episodes": dataset.total_episodes, "steps": dataset.total_steps,
               "seconds": round(time.perf_counter() - start, 1)}
    print(f"{summary['dataset_id']}: {summary['episodes']} episodes, {summary['steps']} steps in "
          f"{summary['path']} ({summary['seconds']} s)")
    return summary
