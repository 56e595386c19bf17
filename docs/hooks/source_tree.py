"""mkdocs hook: the package as its import names lay it out, for mkdocstrings.

pyproject's ``[tool.setuptools.package-dir]`` installs folders of the checkout under
``cnc_gym`` (e.g. ``agents/`` as ``cnc_gym.agents``). An installed wheel has that layout; a
checkout (and its editable install, which griffe reads as the checkout's root) does not. This
hook builds ``build/docs_src/cnc_gym``: symlinks to every entry of ``cnc_gym/`` plus one per
package-dir mapping, the folder mkdocs.yml gives mkdocstrings as its ``paths``.
"""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path

from mkdocs.plugins import event_priority

TREE = Path("build") / "docs_src"


@event_priority(100)  # before mkdocstrings reads its paths
def on_config(config):
    root = Path(config.config_file_path).resolve().parent
    tree = root / TREE
    shutil.rmtree(tree, ignore_errors=True)
    package = tree / "cnc_gym"
    package.mkdir(parents=True)
    for entry in (root / "cnc_gym").iterdir():
        (package / entry.name).symlink_to(entry)
    pyproject = tomllib.loads((root / "pyproject.toml").read_text())
    mapping = pyproject.get("tool", {}).get("setuptools", {}).get("package-dir", {})
    for name, folder in mapping.items():
        top, _, sub = name.partition(".")
        if top == "cnc_gym" and sub and "." not in sub and not (package / sub).exists():
            (package / sub).symlink_to(root / folder)
    return config
