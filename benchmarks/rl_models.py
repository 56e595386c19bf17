"""The RL baselines the SOH benchmark evaluates: models trained by ``cnc_gym.benchmarks.rl_training``.

A run is named ``<task>-<algo>-<obs>`` (``RunSpec.name``) and its model lives in
``benchmarks/models/<name>/`` (``cnc_gym.agents.rl.RLAgent.save``: no pickle). The benchmark's methods
and policies map to runs:

| benchmark name | run | what it is |
|---|---|---|
| ``rl_lstm`` | ``estimation-recurrent_ppo-features`` | sb3-contrib RecurrentPPO (LSTM) on the pass features |
| ``rl_stack`` | ``estimation-ppo-features`` | PPO on the last 4 passes' features |
| ``rl_belief`` | ``estimation-ppo-belief`` | PPO on the last 4 passes' features + the EKF's belief |
| ``rl_belief_only`` | ``estimation-ppo-belief_only`` | PPO on the last 4 passes' EKF belief alone |
| ``rl_belief_maintenance`` | ``maintenance-ppo-belief`` | PPO maintenance on features + the EKF's SOH, std, RUL |
| ``rl_belief_only_maintenance`` | ``maintenance-ppo-belief_only`` | PPO maintenance on the EKF's SOH, std, RUL alone |
| ``rl_maintenance`` | ``maintenance-ppo-features`` | PPO maintenance on the features alone |

``estimator(name)`` / ``policy(name)`` load them for the benchmark as an ``Estimator`` / a
``MaintenancePolicy`` (``cnc_gym.agents.protocols``): a belief run comes wrapped
(``cnc_gym.agents.belief``) so that it takes the raw observations the benchmark replays.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

MODELS = Path(__file__).resolve().parent / "models"
#: Observation kinds that run the EKF beside the agent (``cnc_gym.agents.belief``).
BELIEF_KINDS = ("belief", "belief_only")


@dataclass(frozen=True)
class RunSpec:
    """One training run of ``cnc_gym.benchmarks.rl_training``."""

    task: str
    algo: str
    obs: str  # "features", "belief" or "belief_only"
    n_stack: int
    timesteps: int | None = None  # None: the command's default for the task and algo
    belief: str = "chip"  # the belief's filter a belief run was trained on (cnc_gym.agents.belief.FILTER_KINDS)

    def make_filter(self):
        """A fresh filter of this run's belief (``cnc_gym.agents.belief.belief_filter``)."""
        from cnc_gym.agents.belief import belief_filter

        return belief_filter(self.belief)

    @property
    def name(self) -> str:
        return f"{self.task}-{self.algo}-{self.obs}"

    @property
    def command(self) -> str:
        extra = "" if self.obs == "features" else f" --obs {self.obs}"
        if self.timesteps is not None:
            extra += f" --timesteps {self.timesteps}"
        if self.obs in BELIEF_KINDS and self.belief != "chip":
            extra += f" --belief {self.belief}"
        return f"python -m cnc_gym.benchmarks.rl_training --task {self.task} --algo {self.algo}{extra}"


ESTIMATORS = {
    "rl_lstm": RunSpec("estimation", "recurrent_ppo", "features", 1),
    "rl_stack": RunSpec("estimation", "ppo", "features", 4),
    "rl_belief": RunSpec("estimation", "ppo", "belief", 4),
    "rl_belief_only": RunSpec("estimation", "ppo", "belief_only", 4, timesteps=2_000_000),
}
POLICIES = {
    "rl_belief_maintenance": RunSpec("maintenance", "ppo", "belief", 4),
    "rl_belief_only_maintenance": RunSpec("maintenance", "ppo", "belief_only", 4),
    "rl_maintenance": RunSpec("maintenance", "ppo", "features", 4),
}
#: The belief-state maintenance agents (issue 15's maintenance target is theirs).
BELIEF_POLICIES = tuple(name for name, spec in POLICIES.items() if spec.obs in BELIEF_KINDS)


def load(spec: RunSpec, models: Path | None = None):
    """The run's saved ``RLAgent``; ``FileNotFoundError`` naming the command that trains it."""
    from cnc_gym.agents import rl

    folder = (MODELS if models is None else Path(models)) / spec.name
    if not (folder / rl.META_FILE).exists():
        raise FileNotFoundError(f"no trained model in {folder}: train it with `{spec.command}`")
    return rl.load(folder)


def estimator(name: str, models: Path | None = None):
    """The benchmark's RL estimator ``name`` (``ESTIMATORS``), ready for raw observations."""
    from cnc_gym.agents.belief import BeliefEstimator

    spec = ESTIMATORS[name]
    agent = load(spec, models)
    return BeliefEstimator(agent, spec.make_filter) if spec.obs in BELIEF_KINDS else agent


def policy(name: str, models: Path | None = None):
    """The benchmark's RL maintenance policy ``name`` (``POLICIES``), a
    ``cnc_gym.agents.protocols.MaintenancePolicy`` on raw observations (a belief run wrapped
    in ``BeliefPolicy``, which runs the EKF beside it)."""
    from cnc_gym.agents.belief import BeliefPolicy

    spec = POLICIES[name]
    agent = load(spec, models)
    return BeliefPolicy(agent, make_filter=spec.make_filter) if spec.obs in BELIEF_KINDS else agent
