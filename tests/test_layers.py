"""The package's layer contract (``.importlinter``, issue 28): import-linter on an installed copy,
and the deprecated pre-0.4 module paths."""

from __future__ import annotations

import importlib
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import cnc_gym
from cnc_gym import _moved

ROOT = Path(__file__).resolve().parents[1]


def test_import_contracts_are_kept():
    """`.ci/lint_imports` installs the package into a folder and runs import-linter on it: every
    contract KEPT (a broken contract names the offending import and line)."""
    pytest.importorskip("importlinter")
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if lint is None:
        pytest.skip("lint-imports is not installed next to this python")
    run = subprocess.run(["bash", str(ROOT / ".ci" / "lint_imports"), str(Path(sys.executable).parents[1])],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-2000:]
    assert "BROKEN" not in run.stdout
    # every contract of the file was checked, and the analysis saw agents and benchmarks too
    n_contracts = (ROOT / ".importlinter").read_text().count("[importlinter:contract:")
    assert f"Contracts: {n_contracts} kept, 0 broken." in run.stdout
    n_files = int(run.stdout.split("Analyzed ")[1].split(" files")[0])
    n_sources = sum(1 for d in ("cnc_gym", "agents", "benchmarks") for _ in (ROOT / d).rglob("*.py"))
    assert n_files == n_sources


def test_every_package_is_in_a_layer():
    """A new subpackage or top-level module must be placed in the contract's layers."""
    layers = (ROOT / ".importlinter").read_text().split("layers =")[1].split("\n\n")[0]
    named = {n.strip() for line in layers.splitlines() for n in line.split("|") if n.strip()}
    top = {p.stem if p.is_file() else p.name
           for p in (ROOT / "cnc_gym").iterdir()
           if (p.suffix == ".py" and p.stem != "__init__") or (p.is_dir() and (p / "__init__.py").exists())}
    top |= {"agents", "benchmarks"}
    assert {f"cnc_gym.{m}" for m in top} == named


@pytest.mark.parametrize("old", sorted(_moved.MOVED_MODULES))
def test_old_module_paths_import_with_a_deprecation_warning(old):
    """`import cnc_gym.<old>` gives the very module object of the new home (not a copy), once,
    with a DeprecationWarning naming the new path."""
    new = importlib.import_module(_moved.MOVED_MODULES[old])
    sys.modules.pop(f"cnc_gym.{old}", None)
    with pytest.warns(DeprecationWarning, match=_moved.MOVED_MODULES[old].replace(".", r"\.")):
        mod = importlib.import_module(f"cnc_gym.{old}")
    assert mod is new
    assert sys.modules[f"cnc_gym.{old}"] is new


def test_old_paths_keep_classes_identical():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from cnc_gym.env import CNCMillingEnv as Old  # noqa: F401
        from cnc_gym.simulator import MachiningSimulator as OldSim
    from cnc_gym.envs import CNCMillingEnv
    from cnc_gym.sim.simulator import MachiningSimulator
    assert Old is CNCMillingEnv and OldSim is MachiningSimulator


def test_new_paths_raise_no_warning():
    code = ("import warnings; warnings.simplefilter('error'); import cnc_gym, gymnasium as gym; "
            "import cnc_gym.envs, cnc_gym.shop.scenarios, cnc_gym.sim.simulator; "
            "gym.make('CNCMill-v0').reset(seed=0)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]


@pytest.mark.parametrize("name", cnc_gym.__all__)
def test_public_names_resolve_from_the_package(name):
    value = getattr(cnc_gym, name)
    assert value is not None
    if name in cnc_gym._EXPORTS:
        assert value is getattr(importlib.import_module(cnc_gym._EXPORTS[name]), name)
    assert name in dir(cnc_gym)


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        cnc_gym.nonexistent  # noqa: B018
