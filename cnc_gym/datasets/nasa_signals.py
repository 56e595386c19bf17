"""The measured signals of the NASA milling data set: spindle motor current of case 1, runs 1-2.

``../shared/data/nasa_milling/mill_case1_runs1-2.mat`` (MATLAB struct ``mill``, 1 x 2; from
PyPHM's test fixtures, see the data README) holds the full 9,000-sample signals of case 1
(cast iron, a_p 1.5 mm, 0.5 mm/rev, 200 m/min), runs 1 (VB 0) and 2, sampled at 250 Hz
(Agogino & Goebel 2007). :func:`load_nasa_runs` reads them; :func:`current_statistics`
splits a run's DC spindle-motor current ``smcDC`` [A] into what a comparison with the twin
needs:

* ``idle``: the spindle turning before the cutter reaches the part (samples 0-1199, the first
  4.8 s; the current starts to rise at sample ~1225-1300): the no-load current;
* ``window``: PyPHM's in-cut span, samples 2496-6976 (17.9 s; ``milling_labels.csv``'s
  window_start/window_end), full engagement;
* ``outside_window``: every sample outside that span -- idle, entry and exit together;
* ``engaged_s``: the time the current is above half-way between idle and window (the cut
  with its entry and exit ramps).

Numbers of the two runs (tests/test_nasa_signals.py): idle 1.42 / 1.41 A (std 0.10), window
7.03 / 7.17 A (std 0.21), outside the window 3.86 / 3.98 A, engaged 25.9 / 26.2 s.

:func:`in_cut_statistics` finds the spans from the signal alone, so that a twin pass (which has
no PyPHM window) and a run are split by one rule: *in the cut* is the longest stretch whose
centred 1-s mean is at least 95 % of the highest 1-s mean (the full engagement), *out of the
cut* every other sample of the record, *idle* the samples whose 1-s mean is within 5 % of the
span between the lowest and the highest 1-s mean above the lowest. On the two runs: in the cut
7.03 / 7.17 A (std 0.21 / 0.21) over 20.8 / 20.9 s (PyPHM's window lies inside it), out of the
cut 3.27 / 3.36 A, idle 1.43 / 1.43 A. The out-of-cut mean depends on how much of the record
lies before and after the cut (NASA's records: 36 s; a twin pass: the pass).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.validation import finite_scalar, real_array
from cnc_gym.datasets.nasa import nasa_data_dir

NASA_SIGNALS_FILE = "mill_case1_runs1-2.mat"
#: The data set's sampling rate [Hz] (data README; Agogino & Goebel 2007).
NASA_SAMPLE_RATE = 250.0
#: PyPHM's in-cut span of case 1 (``milling_labels.csv``: window_start, window_end).
NASA_WINDOW = (2496, 6976)
#: Samples before the cutter reaches the part (the current is flat at its idle level up to
#: sample ~1225 in run 2, ~1300 in run 1).
NASA_IDLE = (0, 1200)
SIGNALS = ("smcAC", "smcDC", "vib_table", "vib_spindle", "AE_table", "AE_spindle")


@dataclass(frozen=True)
class NasaRun:
    """One run: its case, run number, VB [m] (NaN if not measured), cutting time so far [s]
    and signals (name -> (9000,) float array, the data set's units: currents in A)."""

    case: int
    run: int
    vb: float
    time: float
    signals: dict


def load_nasa_runs(directory=None) -> list[NasaRun]:
    """The runs of ``mill_case1_runs1-2.mat``; ``FileNotFoundError`` naming the path if absent."""
    from pathlib import Path

    from scipy.io import loadmat

    folder = nasa_data_dir() if directory is None else Path(directory)
    path = folder / NASA_SIGNALS_FILE
    if not path.is_file():
        raise FileNotFoundError(f"NASA milling signals not found: searched {path}; set CNC_GYM_DATA to the folder "
                                f"that holds nasa_milling/{NASA_SIGNALS_FILE}")
    mill = loadmat(path)["mill"]
    runs = []
    for k in range(mill.shape[1]):
        rec = mill[0, k]
        scalar = lambda name: float(np.asarray(rec[name], dtype=float).ravel()[0])  # noqa: E731
        runs.append(NasaRun(int(scalar("case")), int(scalar("run")), scalar("VB") * 1e-3, scalar("time") * 60.0,
                            {name: np.asarray(rec[name], dtype=float).ravel() for name in SIGNALS}))
    return runs


def current_statistics(current, sample_rate: float = NASA_SAMPLE_RATE, window=NASA_WINDOW, idle=NASA_IDLE) -> dict:
    """Idle, in-window and outside-window mean (and std) of a current signal [A], and the
    time [s] it spends above half-way between the idle and the in-window level. ``window``
    and ``idle``: (start, end) sample spans, end exclusive."""
    x = real_array("current", current, finite=True)
    sample_rate = finite_scalar("sample_rate", sample_rate, positive=True)
    if x.ndim != 1:
        raise ValueError(f"current must be 1-D, got shape {x.shape}")
    spans = {}
    for name, span in (("window", window), ("idle", idle)):
        try:
            a, b = span
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a (start, end) pair of sample indices, got {span!r}") from None
        if any(isinstance(v, bool) or not isinstance(v, (int, np.integer)) for v in (a, b)) or not 0 <= a < b <= x.size:
            raise ValueError(f"{name} must be integer indices 0 <= start < end <= {x.size} (the current's length), "
                             f"got {span!r}")
        spans[name] = (int(a), int(b))
    (w0, w1), (i0, i1) = spans["window"], spans["idle"]
    w, i = x[w0:w1], x[i0:i1]
    outside = np.r_[x[:w0], x[w1:]]
    half = 0.5 * (i.mean() + w.mean())
    return {"idle_mean": float(i.mean()), "idle_std": float(i.std()), "window_mean": float(w.mean()),
            "window_std": float(w.std()), "window_s": (w1 - w0) / sample_rate,
            "outside_window_mean": float(outside.mean()) if outside.size else None,
            "engaged_s": float((x > half).sum() / sample_rate)}


def _moving_mean(x: np.ndarray, n: int) -> np.ndarray:
    """The centred ``n``-sample mean at every sample (NaN where the window does not fit)."""
    sums = np.concatenate([[0.0], np.cumsum(x)])
    out = np.full(x.size, np.nan)
    out[n // 2:n // 2 + x.size - n + 1] = (sums[n:] - sums[:-n]) / n
    return out


def in_cut_statistics(current, sample_rate: float = NASA_SAMPLE_RATE, level: float = 0.95) -> dict:
    """In-cut, out-of-cut and idle statistics of a current record [A] sampled at
    ``sample_rate`` [Hz], the spans found from the signal (see the module docstring): in the
    cut, the longest stretch whose centred 1-s mean is >= ``level`` x the highest 1-s mean:
    samples ``in_cut_start`` to ``in_cut_stop`` (end exclusive)."""
    x = real_array("current", current, finite=True)
    sample_rate = finite_scalar("sample_rate", sample_rate, positive=True)
    level = finite_scalar("level", level, positive=True)
    if level >= 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    if sample_rate < 1.0:
        raise ValueError(f"sample_rate must be at least 1 Hz (a 1-s mean needs a sample), got {sample_rate}")
    second = int(round(sample_rate))
    if x.ndim != 1 or x.size < 3 * second:
        raise ValueError(f"current must be 1-D and hold at least 3 s ({3 * second} samples), got shape {x.shape}")
    moving = _moving_mean(x, second)
    full, low = np.nanmax(moving), np.nanmin(moving)
    if not full > low:
        raise ValueError("current has no cut: its 1-s mean is constant")
    if not full > 0.0:
        raise ValueError(f"current must reach a positive level in the cut, its highest 1-s mean is {full}")
    inside = np.where(np.isnan(moving), False, moving >= level * full)
    edges = np.diff(np.r_[0, inside.astype(np.int8), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    k = int(np.argmax(ends - starts))
    a, b = int(starts[k]), int(ends[k])
    idle = np.where(np.isnan(moving), False, moving <= low + 0.05 * (full - low))
    outside = np.r_[x[:a], x[b:]]
    return {"in_cut_mean": float(x[a:b].mean()), "in_cut_std": float(x[a:b].std()), "in_cut_s": (b - a) / sample_rate,
            "in_cut_start_s": a / sample_rate, "in_cut_start": a, "in_cut_stop": b, "full_engagement_mean": float(full),
            "out_of_cut_mean": float(outside.mean()) if outside.size else None,
            "idle_mean": float(x[idle].mean()), "idle_std": float(x[idle].std()), "idle_s": float(idle.sum() / sample_rate)}
