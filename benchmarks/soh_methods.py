"""The SOH benchmark's methods: the shipped ones by name, and anyone's.

A method is a **factory**: a callable of no arguments that returns a fresh estimator
(``cnc_gym.agents.protocols.Estimator``) or maintenance policy (``MaintenancePolicy``),
optionally trainable (``fit(training_lives, context)``: called once per benchmark seed). The
benchmark looks names up in this order:

1. ``--method NAME=package.module:factory`` (``spec(...)``; the module importable from the
   current directory or ``sys.path``), also ``BenchmarkConfig.plugins``;
2. the entry-point group ``cnc_gym.methods`` of installed packages (``pyproject.toml``:
   ``[project.entry-points."cnc_gym.methods"] my_ekf = "my_pkg.methods:make_ekf"``);
3. the shipped ones (``BUILTIN``).

An estimator is scored on estimation and RUL and, with a threshold on its SOH tuned on the
training tools, as a maintenance policy (``threshold_<name>``); a policy on maintenance.

**References** are not methods: ``taylor_prior`` and ``clairvoyant`` bound ``gap_closed`` and,
with ``ekf``, are what every method is compared to (``REFERENCES``: they always run); the
maintenance ``oracle`` (``cnc_gym.agents.oracle``) and the tuned ``fixed_interval`` always run.
"""

from __future__ import annotations

import importlib
import sys
from importlib import metadata
from pathlib import Path

from cnc_gym.agents.protocols import check_estimator, check_policy
from cnc_gym.benchmarks import rl_models

ENTRY_POINTS = "cnc_gym.methods"
#: Estimators every run includes: the prior and the clairvoyant bound gap_closed; every method is
#: compared to ekf and the prior.
REFERENCES = ("taylor_prior", "clairvoyant", "ekf")


def _taylor_prior():
    from cnc_gym.agents.baselines import TaylorPrior

    return TaylorPrior()


def _clairvoyant():
    from cnc_gym.agents.ekf import ClairvoyantEKF

    return ClairvoyantEKF()


def _ekf_v1():
    from cnc_gym.agents.ekf import WearEKF

    return WearEKF.v1()


def _ekf():
    from cnc_gym.agents.ekf import WearEKF

    return WearEKF()


def _pf():
    from cnc_gym.agents.pf import WearPF

    return WearPF()


class _Supervised:
    """The supervised regressor's factory with the benchmark's sizes (``epochs``,
    ``calibration_tools``: ``BenchmarkConfig``)."""

    def __init__(self, epochs: int = 100, calibration_tools: int = 3) -> None:
        self.epochs, self.calibration_tools = epochs, calibration_tools

    def __call__(self):
        from cnc_gym.agents.supervised import SupervisedEstimator

        return SupervisedEstimator.untrained(epochs=self.epochs, calibration_tools=self.calibration_tools)


class _RL:
    """A shipped RL model's factory (``cnc_gym.benchmarks.rl_models``)."""

    def __init__(self, name: str, policy: bool) -> None:
        self.name, self.policy = name, policy

    def __call__(self):
        return rl_models.policy(self.name) if self.policy else rl_models.estimator(self.name)


#: The shipped estimators, in the results' order, then the shipped maintenance policies.
BUILTIN_ESTIMATORS = {"taylor_prior": _taylor_prior, "clairvoyant": _clairvoyant, "ekf_v1": _ekf_v1, "ekf": _ekf, "pf": _pf,
                      "supervised": _Supervised(),
                      **{name: _RL(name, False) for name in rl_models.ESTIMATORS}}
BUILTIN_POLICIES = {name: _RL(name, True) for name in rl_models.POLICIES}
BUILTIN = {**BUILTIN_ESTIMATORS, **BUILTIN_POLICIES}


def parse(text: str) -> tuple[str, str]:
    """``"NAME=package.module:factory"`` -> (NAME, "package.module:factory"); ``ValueError``
    naming what is wrong."""
    name, sep, target = text.partition("=")
    name, target = name.strip(), target.strip()
    if not sep or not name or not name.isidentifier():
        raise ValueError(f"--method must be NAME=package.module:factory with NAME an identifier, got {text!r}")
    module, colon, attr = target.partition(":")
    if not colon or not module or not attr:
        raise ValueError(f"--method {name}: the target must be package.module:factory, got {target!r}")
    if name in REFERENCES or name in ("oracle", "fixed_interval"):
        raise ValueError(f"--method {name}: {name!r} is a reference's name; choose another")
    return name, target


def load_target(target: str):
    """The factory ``package.module:attr`` (dotted attributes allowed), importable from the
    current directory too; ``ValueError`` naming the module or attribute that is missing."""
    module_name, _, attr = target.partition(":")
    cwd = str(Path.cwd())
    if cwd not in sys.path:
        sys.path.append(cwd)
    try:
        obj = importlib.import_module(module_name)
    except ImportError as err:
        raise ValueError(f"method factory {target!r}: cannot import module {module_name!r} ({err})") from err
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"method factory {target!r}: module {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise ValueError(f"method factory {target!r} is not callable")
    return obj


def entry_point_factories() -> dict:
    """{name: factory} of the installed packages' ``cnc_gym.methods`` entry points."""
    out = {}
    for ep in metadata.entry_points(group=ENTRY_POINTS):
        out[ep.name] = ep
    return out


def factories(plugins=(), epochs: int = 100, calibration_tools: int = 3) -> dict:
    """{name: factory} of every method the benchmark knows: ``plugins`` ((name, target)
    pairs) over the entry points over the shipped ones."""
    out = dict(BUILTIN)
    out["supervised"] = _Supervised(epochs, calibration_tools)
    for name, ep in entry_point_factories().items():
        out[name] = _EntryPoint(ep.name, ep.value)
    for name, target in plugins:
        out[name] = _Target(target)
    return out


class _Target:
    """A ``module:factory`` loaded where it is called (a Ray worker imports it itself)."""

    def __init__(self, target: str) -> None:
        self.target = target

    def __call__(self):
        return load_target(self.target)()


class _EntryPoint(_Target):
    def __init__(self, name: str, value: str) -> None:
        super().__init__(value)
        self.name = name


def build(name: str, known: dict):
    """A fresh object of method ``name`` (``known``: ``factories()``); ``ValueError`` listing
    the known names when it is none of them."""
    if name not in known:
        raise ValueError(f"method {name!r} is unknown: give --method {name}=package.module:factory, install a package "
                         f"with a {ENTRY_POINTS!r} entry point, or choose among {', '.join(known)}")
    return known[name]()


def kind(name: str, obj) -> str:
    """``"estimator"`` or ``"policy"``: which protocol ``obj`` follows -- its declared
    ``benchmark_kind`` if it has one (an object with both sets of methods, e.g. an RL agent),
    else the one it implements (an estimator if both); ``TypeError`` saying what it lacks."""
    declared = getattr(obj, "benchmark_kind", None)
    checks = {"estimator": check_estimator, "policy": check_policy}
    if declared is not None:
        if declared not in checks:
            raise TypeError(f"method {name!r}: benchmark_kind must be 'estimator' or 'policy', got {declared!r}")
        checks[declared](obj)
        return declared
    errors = {}
    for k, check in checks.items():
        try:
            check(obj)
            return k
        except TypeError as err:
            errors[k] = err
    raise TypeError(f"method {name!r} ({type(obj).__name__}) is neither an estimator ({errors['estimator']}) "
                    f"nor a maintenance policy ({errors['policy']})")
