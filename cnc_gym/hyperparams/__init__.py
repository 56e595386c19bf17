"""rl-zoo3 hyper-parameter files of the cnc-gym environments (``ppo.yml``, ``ppo_lstm.yml``,
``dqn.yml``: rl-zoo3's format, top-level keys the env ids)::

    python -m rl_zoo3.train --algo ppo --env CNCMill-v0 --gym-packages cnc_gym --num-threads 1 \\
        --conf-file $(python -c "import cnc_gym.hyperparams as h; print(h.path('ppo'))")
"""

from __future__ import annotations

from pathlib import Path

#: The algorithms (rl-zoo3's ``--algo`` names) with a shipped file.
ALGOS = ("ppo", "ppo_lstm", "dqn")


def path(algo: str) -> Path:
    """The shipped rl-zoo3 hyper-parameter file of ``algo`` (one of :data:`ALGOS`)."""
    if algo not in ALGOS:
        raise ValueError(f"no cnc-gym hyper-parameter file for algo {algo!r}; choices: {', '.join(ALGOS)}")
    return Path(__file__).resolve().parent / f"{algo}.yml"


__all__ = ["ALGOS", "path"]
