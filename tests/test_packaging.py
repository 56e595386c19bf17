"""The release: the sdist and the wheel built from it hold everything the code reads at run
time, under the one import name ``cnc_gym`` (issue 22).

The wheel is built as a user's ``pip install`` would (``python -m build``: the sdist first,
then the wheel from the unpacked sdist), without build isolation so that the test needs no
network. ``.ci/run`` installs that wheel into a fresh venv and runs it from outside the
checkout (``.ci/wheel_smoke.py``).
"""

from __future__ import annotations

import email.parser
import importlib
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import pytest

import cnc_gym
from cnc_gym.shop import programs
from cnc_gym.benchmarks import rl_models

ROOT = Path(__file__).resolve().parents[1]
#: Checkout folder -> its installed package (pyproject's ``package-dir``).
INSTALLED_AS = {"cnc_gym": "cnc_gym", "agents": "cnc_gym/agents", "benchmarks": "cnc_gym/benchmarks"}
#: Files of the package folders that are not shipped: the checkout's published results
#: (README's tables are generated from them) and compiled caches.
NOT_SHIPPED = ("benchmarks/results/",)

pytest.importorskip("build", reason="the test extra's 'build' builds the sdist and the wheel")


def _build(kind: str, source: Path, out: Path) -> Path:
    done = subprocess.run([sys.executable, "-m", "build", f"--{kind}", "--no-isolation", "--outdir", str(out), str(source)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    (built,) = out.glob("*.whl" if kind == "wheel" else "*.tar.gz")
    return built


@pytest.fixture(scope="module")
def release(tmp_path_factory) -> dict:
    """The sdist of the checkout and the wheel built from the unpacked sdist."""
    out = tmp_path_factory.mktemp("dist")
    sdist = _build("sdist", ROOT, out)
    with tarfile.open(sdist) as archive:
        archive.extractall(out / "src", filter="data")
    (unpacked,) = (out / "src").iterdir()
    wheel = _build("wheel", unpacked, out / "wheel")
    with zipfile.ZipFile(wheel) as archive:
        wheel_files = set(archive.namelist())
        dist_info = f"cnc_gym-{cnc_gym.__version__}.dist-info"
        metadata = email.parser.Parser().parsestr(archive.read(f"{dist_info}/METADATA").decode())
        entry_points = archive.read(f"{dist_info}/entry_points.txt").decode()
    with tarfile.open(sdist) as archive:
        sdist_files = {name.split("/", 1)[1] for name in archive.getnames() if "/" in name}
    return {"sdist": sdist, "wheel": wheel, "wheel_files": wheel_files, "sdist_files": sdist_files,
            "metadata": metadata, "entry_points": entry_points, "dist_info": dist_info}


def _checkout_files() -> dict[str, str]:
    """Every file of the package folders (what git tracks or would: not ignored) -> its path in the wheel."""
    tracked = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", *INSTALLED_AS],
                             cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    shipped = {}
    for path in tracked:
        if path.startswith(NOT_SHIPPED) or not (ROOT / path).is_file():
            continue
        folder, rest = path.split("/", 1)
        shipped[path] = f"{INSTALLED_AS[folder]}/{rest}"
    return shipped


@pytest.mark.slow
def test_wheel_installs_only_cnc_gym(release):
    tops = {name.split("/")[0] for name in release["wheel_files"]}
    assert tops == {"cnc_gym", release["dist_info"]}, sorted(tops)
    assert not any(name.startswith(("agents/", "benchmarks/", "tests/")) for name in release["wheel_files"])


@pytest.mark.slow
def test_wheel_holds_every_file_of_the_package_folders(release):
    """Every tracked file under cnc_gym/, agents/ and benchmarks/ (code, the part library, the
    hyper-parameter files, the trained models) is in the wheel at its installed path: a new
    subpackage missing from pyproject's ``packages`` or a data file missing from
    ``package-data`` fails here."""
    expected = _checkout_files()
    missing = sorted(path for path, name in expected.items() if name not in release["wheel_files"])
    assert not missing, f"not in the wheel: {missing}"
    # nothing but those (and the dist-info) in the wheel: no stray build products
    extra = sorted(set(release["wheel_files"]) - set(expected.values()) - {n for n in release["wheel_files"]
                                                                            if n.startswith(release["dist_info"])})
    assert not extra, extra


@pytest.mark.slow
def test_wheel_holds_what_the_code_reads_at_run_time(release):
    """The named run-time data, each where its reader looks for it."""
    files = release["wheel_files"]
    parts = programs.parts()
    assert set(parts) == {"contour", "face", "pocket", "slot"}
    assert {f"cnc_gym/shop/parts/{p}.nc" for p in parts} <= files
    assert {f"cnc_gym/hyperparams/{a}.yml" for a in ("ppo", "ppo_lstm", "dqn")} <= files
    runs = {spec.name for spec in (*rl_models.ESTIMATORS.values(), *rl_models.POLICIES.values())}
    assert len(runs) == 7
    for run in runs:
        for name in ("agent.json", "model.zip", "normalization.npz"):
            assert f"cnc_gym/benchmarks/models/{run}/{name}" in files, (run, name)
    # the readers' folders are the installed package's (not the checkout's root)
    assert programs.PARTS_DIR == Path(cnc_gym.__file__).parent / "shop" / "parts"
    assert rl_models.MODELS == Path(rl_models.__file__).parent / "models"


@pytest.mark.slow
def test_metadata_version_and_console_script(release):
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert pyproject["project"]["dynamic"] == ["version"]
    assert release["metadata"]["Version"] == cnc_gym.__version__ == "0.4.0.dev0"
    assert release["sdist"].name == f"cnc_gym-{cnc_gym.__version__}.tar.gz"
    assert "cnc-gym = cnc_gym.cli:main" in release["entry_points"]
    assert pyproject["project"]["scripts"] == {"cnc-gym": "cnc_gym.cli:main"}


@pytest.mark.slow
def test_sdist_holds_the_sources_tests_docs_and_changelog(release):
    files = release["sdist_files"]
    for path in _checkout_files():
        assert path in files, path
    for path in ("pyproject.toml", "README.md", "CHANGELOG.md", "MANIFEST.in", "tests/test_packaging.py",
                 "tests/oracle/pipeline.py", "docs/model.md", ".ci/run", ".ci/wheel_smoke.py"):
        assert path in files, path
    assert not any("__pycache__" in name or name.endswith((".pyc", ".nbi", ".nbc")) for name in files)


def test_changelog_has_this_version():
    text = (ROOT / "CHANGELOG.md").read_text()
    assert "Keep a Changelog" in text and "Semantic Versioning" in text
    if ".dev" in cnc_gym.__version__:  # a development version: its changes are under Unreleased
        assert "## [Unreleased]\n\n###" in text
    else:
        assert f"## [{cnc_gym.__version__}] - " in text
    assert "## [0.3.0] - " in text and "## [0.1.0] - " in text


@pytest.mark.parametrize("old, new", [("agents", "cnc_gym.agents"), ("benchmarks", "cnc_gym.benchmarks")])
def test_old_top_level_names_say_the_new_one(old, new, monkeypatch):
    """From a checkout's root the folders lie on sys.path under their pre-0.3 names: importing
    them so is an ImportError that names the new import, never a second copy of the modules."""
    monkeypatch.syspath_prepend(str(ROOT))
    monkeypatch.delitem(sys.modules, old, raising=False)
    with pytest.raises(ImportError, match=rf"'{old}' is installed as '{new}' since cnc-gym 0.3: .*python -m {new}\.X"):
        importlib.import_module(f"{old}.baselines" if old == "agents" else f"{old}.soh")
    assert importlib.import_module(new).__file__ == str(ROOT / old / "__init__.py")


def test_the_command_runs_as_python_m_cnc_gym_and_names_unknown_commands(capsys):
    from cnc_gym import cli

    done = subprocess.run([sys.executable, "-m", "cnc_gym", "--help"], capture_output=True, text=True, cwd=ROOT.parent)
    assert done.returncode == 0 and "cnc-gym benchmark" in done.stdout
    assert cli.main(["nope"]) == 2
    assert "unknown command 'nope'; choose one of ['benchmark', 'dataset', 'demo', 'plot', 'score']" in capsys.readouterr().err
    for module, function in cli.COMMANDS.values():  # every command's entry point exists
        assert callable(getattr(importlib.import_module(module), function))
