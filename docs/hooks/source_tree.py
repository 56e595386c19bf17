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
    pyproject = tomllib.loads((root / "pyproject.toml").read_text())
    mapping = pyproject.get("tool", {}).get("setuptools", {}).get("package-dir", {})
    # the package's own folder: package-dir's "cnc_gym" or "" (a src layout), else the root's
    source = root / mapping.get("cnc_gym", Path(mapping.get("", ".")) / "cnc_gym")
    for entry in source.iterdir():
        (package / entry.name).symlink_to(entry)
    for name, folder in mapping.items():
        top, _, sub = name.partition(".")
        if top == "cnc_gym" and sub and "." not in sub:  # the mapping wins, as in setuptools
            (package / sub).unlink(missing_ok=True)
            (package / sub).symlink_to(root / folder)
    return config
