"""The interfaces of an SOH method: what the benchmark (``cnc-gym benchmark``) calls, one
signature each.

An **estimator** (``Estimator``) follows one tool::

    est.reset(context, first_observation=None)   # a new tool; context: EstimatorContext
    est.update(observation)                      # after each pass
    est.estimate() -> Estimate                   # soh, soh_std, vb [m], rul_passes, rul_seconds

A **maintenance policy** (``MaintenancePolicy``) runs a shift of ``CNCMillMaintenance-v0``::

    policy.reset(context)                        # a shift starts, with a new tool
    policy.act(observation, broke) -> 0 | 1      # after every observation (the shift's first:
                                                 # the tool's reset observation); 1 replaces
                                                 # the tool before the next pass

``broke`` is what the machine reports with the observation (``info["broke"]``): the tool broke
on the pass the observation shows. The observation is then the broken tool's, the spindle
already holds a fresh tool (the next observation is its first pass), and a replacement now
would discard that fresh tool. After the policy's own replacement the next observation is the
new tool's first pass. A policy follows its tools from these two events.

Either may also be **trainable** (``Trainable``): ``fit(training_lives, context)`` is called
once per benchmark seed before it is evaluated, with the recorded training lives
(``cnc_gym.agents.episodes.ToolSet``: observations *and* the truth, training data only) and a
``FitContext`` (the training scenarios' nominal knowledge and the seed).

``context`` (``cnc_gym.agents.baselines.EstimatorContext``) is nominal knowledge only: the
catalogue, the nominal wear law, the program and the published spreads of the shop floor,
and the observation's ``FeatureLayout``. A method reads features by name from
``context.layout`` and refuses (``ValueError`` naming them: ``context.require``) a layout
without the features it needs. It never sees ``info``, an episode's draws or the simulator's
per-tool parameters.

``check_estimator`` / ``check_policy`` say what an object lacks (``TypeError`` naming the
method or the argument); the benchmark calls them on every method it is given.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from cnc_gym.agents.baselines import Estimate, EstimatorContext


@runtime_checkable
class Estimator(Protocol):
    """A tool-wear / SOH estimator (module docstring)."""

    def reset(self, context: EstimatorContext, first_observation: np.ndarray | None = None) -> None: ...

    def update(self, observation: np.ndarray) -> None: ...

    def estimate(self) -> Estimate: ...


@runtime_checkable
class MaintenancePolicy(Protocol):
    """A tool-replacement policy (module docstring)."""

    def reset(self, context: EstimatorContext) -> None: ...

    def act(self, observation: np.ndarray, broke: bool) -> int: ...


@dataclass(frozen=True)
class FitContext:
    """What ``fit`` is given besides the training lives: each training scenario's nominal
    knowledge (``contexts``, by scenario name) and the benchmark seed (``seed``: a method
    trained per seed draws its randomness from it)."""

    contexts: dict = field(default_factory=dict)
    seed: int = 0


@runtime_checkable
class Trainable(Protocol):
    """A method trained on recorded training lives before it is evaluated."""

    def fit(self, training_lives, context: FitContext) -> None: ...


#: method -> its parameters after ``self`` (names and order checked by ``_check``).
_ESTIMATOR = {"reset": ("context", "first_observation"), "update": ("observation",), "estimate": ()}
_POLICY = {"reset": ("context",), "act": ("observation", "broke")}


def _check(obj, methods: dict, kind: str) -> None:
    for name, params in methods.items():
        fn = getattr(obj, name, None)
        if not callable(fn):
            raise TypeError(f"{type(obj).__name__} is not a {kind}: it has no method {name}{params}")
        try:
            signature = inspect.signature(fn)
        except (TypeError, ValueError):  # a builtin: cannot tell
            continue
        positional = [p for p in signature.parameters.values()
                      if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
        if any(p.kind == p.VAR_POSITIONAL for p in signature.parameters.values()):
            continue
        if len(positional) < len(params):
            raise TypeError(f"{type(obj).__name__}.{name} must take {params}, takes "
                            f"{tuple(p.name for p in positional)}")
        required = [p for p in positional if p.default is p.empty]
        if len(required) > len(params) or (name == "reset" and kind == "estimator" and len(required) > 1):
            raise TypeError(f"{type(obj).__name__}.{name} must be callable as {name}{params[:1] if name == 'reset' else params}"
                            f", requires {tuple(p.name for p in required)}")


def check_estimator(obj) -> None:
    """``TypeError`` naming what ``obj`` lacks to be an ``Estimator``."""
    _check(obj, _ESTIMATOR, "estimator")


def check_policy(obj) -> None:
    """``TypeError`` naming what ``obj`` lacks to be a ``MaintenancePolicy``."""
    _check(obj, _POLICY, "maintenance policy")


def is_trainable(obj) -> bool:
    """Whether ``obj`` has a ``fit(training_lives, context)``."""
    return callable(getattr(obj, "fit", None))
