"""The regressor's rows: a tool life's post-pass observations as network inputs (``build_inputs``,
with ``history`` and ``first_pass``), their VB targets, and the inputs' ``Standardiser``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from cnc_gym.agents.episodes import ToolLife, ToolSet
from cnc_gym.machine.features import DEFAULT_LAYOUT

#: Features of one pass (CNCMill-v0's feature observation).
N_FEATURES = DEFAULT_LAYOUT.size
#: VB unit of the regression target: micrometres.
UM = 1e-6
#: A training feature with std <= CONSTANT_REL_STD |mean| (or std 0) is constant: ignored.
CONSTANT_REL_STD = 1e-6
#: Standardised inputs are clipped to +-INPUT_CLIP (out-of-range passes stay bounded).
INPUT_CLIP = 10.0


#: Network and training precision.
DTYPE = torch.float32


def _check_observations(name: str, observations, width: int = N_FEATURES) -> np.ndarray:
    """(n, width) finite float64 array, or ValueError naming ``name``, its shape or values."""
    arr = np.asarray(observations, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] == 0:
        raise ValueError(f"{name} must have shape (n >= 1, {width}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr).all(axis=1)).tolist()
        raise ValueError(f"{name} must be finite, got NaN or inf in rows {bad}")
    return arr


def build_inputs(observations: np.ndarray, history: int, first_pass: bool) -> np.ndarray:
    """One tool's consecutive post-pass rows (n, 28) -> network inputs (n, 28 (history + 1 +
    first_pass)): each row, its ``history`` predecessors newest first (row 0 stands in before
    the start), then, with ``first_pass``, row 0 itself (the tool's first pass)."""
    n = observations.shape[0]
    blocks = [observations[np.maximum(np.arange(n) - k, 0)] for k in range(history + 1)]
    if first_pass:
        blocks.append(np.repeat(observations[:1], n, axis=0))
    return np.concatenate(blocks, axis=1)


def _tool_rows(tool: ToolLife, history: int, first_pass: bool) -> tuple[np.ndarray, np.ndarray]:
    """Inputs and VB [m] of a tool's post-pass rows (t >= 1)."""
    obs = np.asarray(tool.observations, dtype=float)
    vb = np.asarray(tool.vb, dtype=float)
    if obs.ndim != 2 or obs.shape[1] != N_FEATURES:
        raise ValueError(f"tool observations must have shape (T + 1, {N_FEATURES}), got {obs.shape}")
    if vb.shape != (obs.shape[0],):
        raise ValueError(f"tool vb must have shape ({obs.shape[0]},) like its observations, got {vb.shape}")
    if not (np.all(np.isfinite(obs)) and np.all(np.isfinite(vb))):
        raise ValueError("tool observations and vb must be finite, got NaN or inf")
    return build_inputs(obs[1:], history, first_pass), vb[1:]


def _tool_list(tools) -> list[ToolLife]:
    if not isinstance(tools, (ToolSet, Sequence)):
        raise TypeError(f"tools must be a ToolSet or a sequence of ToolLife, got {type(tools).__name__}")
    tools = list(tools)
    if not tools:
        raise ValueError("tools must hold at least one tool life, got 0")
    return tools


def _stack_tools(tools: list[ToolLife], history: int, first_pass: bool) -> tuple[np.ndarray, np.ndarray]:
    rows = [_tool_rows(t, history, first_pass) for t in tools]  # ToolLife holds >= 1 pass
    return np.concatenate([x for x, _ in rows]), np.concatenate([y for _, y in rows])


@dataclass(frozen=True)
class Standardiser:
    """x -> clip((x - mean) inv_scale, +-INPUT_CLIP); inv_scale 0 for constant features."""

    mean: np.ndarray
    inv_scale: np.ndarray

    @classmethod
    def from_rows(cls, x: np.ndarray) -> "Standardiser":
        mean, std = x.mean(axis=0), x.std(axis=0)
        constant = (std == 0) | (std <= CONSTANT_REL_STD * np.abs(mean))
        return cls(mean, np.where(constant, 0.0, 1.0 / np.where(constant, 1.0, std)))

    def __call__(self, x: np.ndarray) -> torch.Tensor:
        z = np.clip((x - self.mean) * self.inv_scale, -INPUT_CLIP, INPUT_CLIP)
        return torch.as_tensor(z, dtype=DTYPE)
