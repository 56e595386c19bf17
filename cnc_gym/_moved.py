"""Names that moved: the pre-0.3 top-level ``agents`` / ``benchmarks`` and the pre-0.4 flat modules.

Since cnc-gym 0.3 only ``cnc_gym`` is an import name: the repository's folders ``agents/`` and
``benchmarks/`` are installed as ``cnc_gym.agents`` and ``cnc_gym.benchmarks`` (pyproject's
``package-dir``), so the package cannot collide with another distribution's ``agents`` (the
OpenAI Agents SDK's import name). Imported by their old names -- from a checkout's root, where
the folders lie on ``sys.path`` -- they raise :func:`old_name_error` instead of loading a second
copy of every module under another name.

Since cnc-gym 0.4 the flat modules live in layer subpackages (``process``, ``machine``,
``effects``, ``sim``, ``shop``, ``viz``, ``envs``; ``.importlinter`` holds the contract).
Their old paths (``cnc_gym.env``, ``cnc_gym.contact``, ...) keep working for one release:
:class:`MovedFinder` resolves ``import cnc_gym.env`` to the module object of its new home (the
same object, not a copy: classes, pickles and ``isinstance`` agree) with a
``DeprecationWarning`` naming the new path. Removed in 0.5.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

#: Old module (under ``cnc_gym``) -> its new home. Removed in cnc-gym 0.5.
MOVED_MODULES = {
    "_validation": "cnc_gym._util.validation",
    "_atomic": "cnc_gym._util.atomic",
    "_jit": "cnc_gym._util.jit",
    "backends": "cnc_gym._util.backends",
    "kinematics": "cnc_gym.machine.kinematics",
    "spindle": "cnc_gym.machine.spindle",
    "sensors": "cnc_gym.machine.sensors",
    "noise": "cnc_gym.machine.noise",
    "machines": "cnc_gym.machine.presets",
    "features": "cnc_gym.machine.features",
    "acquisition": "cnc_gym.machine.acquisition",
    "trajectory": "cnc_gym.process.trajectory",
    "contact": "cnc_gym.process.contact",
    "cutting": "cnc_gym.process.cutting",
    "wear": "cnc_gym.process.wear",
    "materials": "cnc_gym.process.materials",
    "pass_plan": "cnc_gym.sim.pass_plan",
    "program": "cnc_gym.sim.program",
    "simulator": "cnc_gym.sim.simulator",
    "pool": "cnc_gym.sim.pool",
    "results": "cnc_gym.sim.results",
    "machine_state": "cnc_gym.sim.machine_state",
    "realism": "cnc_gym.effects.realism",
    "gcode": "cnc_gym.shop.gcode",
    "programs": "cnc_gym.shop.programs",
    "scenarios": "cnc_gym.shop.scenarios",
    "figures": "cnc_gym.viz.figures",
    "env": "cnc_gym.envs",
}


def old_name_error(old: str, new: str) -> ImportError:
    """The error for importing the folder now installed as ``new`` by its old name ``old``."""
    return ImportError(
        f"{old!r} is installed as {new!r} since cnc-gym 0.3: write 'import {new}.X' for "
        f"'import {old}.X' and 'python -m {new}.X' for 'python -m {old}.X'",
        name=old)


class _AliasLoader(importlib.abc.Loader):
    """Loads an old module path as the module object of its new home."""

    def __init__(self, new: str):
        self.new = new

    def create_module(self, spec):
        return None  # a placeholder; exec_module swaps in the real module

    def exec_module(self, module) -> None:
        warnings.warn(f"{module.__name__} moved to {self.new} in cnc-gym 0.4; the old path is "
                      f"removed in 0.5", DeprecationWarning, stacklevel=2)
        # the import system returns whatever sys.modules holds under the name after exec_module
        sys.modules[module.__name__] = importlib.import_module(self.new)


class MovedFinder(importlib.abc.MetaPathFinder):
    """Finds ``cnc_gym.<old>`` for every ``<old>`` in :data:`MOVED_MODULES` (installed last on
    ``sys.meta_path`` by ``cnc_gym/__init__.py``: the real modules are always found first)."""

    def find_spec(self, fullname, path=None, target=None):
        head, _, old = fullname.partition(".")
        if head != "cnc_gym" or old not in MOVED_MODULES:
            return None
        return importlib.util.spec_from_loader(fullname, _AliasLoader(MOVED_MODULES[old]))


def install() -> None:
    """Put one :class:`MovedFinder` on ``sys.meta_path`` (idempotent)."""
    if not any(isinstance(f, MovedFinder) for f in sys.meta_path):
        sys.meta_path.append(MovedFinder())
