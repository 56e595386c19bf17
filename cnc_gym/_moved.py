"""The pre-0.3 top-level names ``agents`` and ``benchmarks``.

Since cnc-gym 0.3 only ``cnc_gym`` is an import name: the repository's folders ``agents/`` and
``benchmarks/`` are installed as ``cnc_gym.agents`` and ``cnc_gym.benchmarks`` (pyproject's
``package-dir``), so the package cannot collide with another distribution's ``agents`` (the
OpenAI Agents SDK's import name). Imported by their old names -- from a checkout's root, where
the folders lie on ``sys.path`` -- they raise this error instead of loading a second copy of
every module under another name.
"""

from __future__ import annotations


def old_name_error(old: str, new: str) -> ImportError:
    """The error for importing the folder now installed as ``new`` by its old name ``old``."""
    return ImportError(
        f"{old!r} is installed as {new!r} since cnc-gym 0.3: write 'import {new}.X' for "
        f"'import {old}.X' and 'python -m {new}.X' for 'python -m {old}.X'",
        name=old)
