"""What every figure shares: matplotlib imported lazily (the ``plot`` extra), the atomic PNG
writer (``save_figure``) and the centimetre unit of the kinematics plots.
"""

from __future__ import annotations

from pathlib import Path

from cnc_gym._util.atomic import atomic_write

CM = 0.01


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path) -> Path:
    """Save ``fig`` as PNG to ``path`` atomically and close it."""
    try:
        return atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=110, bbox_inches="tight"))
    finally:
        pyplot().close(fig)
