"""The per-pass feature vector, defined once: names, units, slices and the computation.

A :class:`FeatureLayout` is built from the sensed channels (``sensors.CHANNELS``). Its
entries, in order:

1. per channel, over the samples where the tool is engaged: ``mean``, ``std``, ``rms``,
   ``peak`` (largest absolute value) and ``tooth_energy`` (squared amplitude of the DFT
   component at the tooth-passing frequency f_tp = N omega / (2 pi));
2. the programmed conditions and the tool's clock: ``spindle_speed`` [rad/s], ``feed``
   (largest commanded feed of the cutting moves) [m/s], ``depth`` (axial depth of cut) [m],
   ``material_id`` (``scenarios.MATERIAL_IDS``), ``cutting_time`` (cumulative engaged time of
   the tool) [s];
3. appended: per channel ``air_mean`` (mean over the pass's samples where the tool is not
   engaged -- approach, air cut, exit: the level real monitoring systems reference the cut
   to) and ``rev_energy`` (squared amplitude at the spindle frequency omega / (2 pi) over the
   engaged samples: the once-per-revolution line of runout or of a chipped flute); then
   ``radial_depth`` [m] (programmed radial engagement a_e; the tool diameter for a slot)
   and ``path_id`` (``PATH_IDS``).

With the default channels (torque, speed, current) the first 20 entries are those of
cnc-gym 0.1: torque 0-4, speed 5-9, current 10-14, conditions 15-19.

"Engaged" is the tool-workpiece engagement of the program on the part -- geometry a CAM
system knows from the program and the stock, independent of the wear.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from cnc_gym._util.jit import kernel
from cnc_gym.machine.sensors import CHANNELS, DEFAULT_CHANNELS, check_channels

#: The five statistics of each channel over the engaged samples.
STATS = ("mean", "std", "rms", "peak", "tooth_energy")
#: Programmed conditions and the tool's clock, after the channel statistics.
CONDITIONS = ("spindle_speed", "feed", "depth", "material_id", "cutting_time")
CONDITION_UNITS = ("rad/s", "m/s", "m", "-", "s")
#: Appended per channel.
EXTRAS = ("air_mean", "rev_energy")
#: Appended programmed conditions of the part.
PART_CONDITIONS = ("radial_depth", "path_id")
PART_CONDITION_UNITS = ("m", "-")
#: The programmed conditions of a part (known before it is cut; ``cutting_time`` is not one).
PROGRAMMED = ("spindle_speed", "feed", "depth", "material_id") + PART_CONDITIONS
#: Path kinds of a part's cutting moves, as observed in ``path_id``.
PATH_IDS = {"slot": 0, "side": 1, "pocket": 2, "thesis": 3}


@dataclass(frozen=True)
class FeatureLayout:
    """Names, units and positions of the feature vector for ``channels``.

    ``index(name)`` gives one entry's position (e.g. ``"torque.mean"``, ``"cutting_time"``);
    ``channel(name)`` the slice of a channel's five statistics; ``names``/``units`` list all.
    """

    channels: tuple = DEFAULT_CHANNELS
    names: tuple = field(init=False)
    units: tuple = field(init=False)

    def __post_init__(self) -> None:
        channels = check_channels(self.channels)
        object.__setattr__(self, "channels", channels)
        names, units = [], []
        for c in channels:
            u = CHANNELS[c].unit
            names += [f"{c}.{s}" for s in STATS]
            units += [u, u, u, u, f"({u})^2"]
        names += list(CONDITIONS)
        units += list(CONDITION_UNITS)
        for c in channels:
            u = CHANNELS[c].unit
            names += [f"{c}.{s}" for s in EXTRAS]
            units += [u, f"({u})^2"]
        names += list(PART_CONDITIONS)
        units += list(PART_CONDITION_UNITS)
        object.__setattr__(self, "names", tuple(names))
        object.__setattr__(self, "units", tuple(units))

    @property
    def size(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Position of feature ``name``; ``KeyError`` listing the names otherwise."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no feature {name!r}; features: {list(self.names)}") from None

    def channel(self, name: str) -> slice:
        """The slice of channel ``name``'s five statistics."""
        start = self.index(f"{name}.mean")
        return slice(start, start + len(STATS))

    @property
    def conditions(self) -> slice:
        """The slice of the programmed conditions and the cutting time."""
        start = self.index(CONDITIONS[0])
        return slice(start, start + len(CONDITIONS))

    def table(self) -> str:
        """Markdown table of the layout (for docs)."""
        rows = ["| index | feature | unit |", "|---|---|---|"]
        rows += [f"| {k} | `{n}` | {u} |" for k, (n, u) in enumerate(zip(self.names, self.units))]
        return "\n".join(rows)


@lru_cache(maxsize=32)
def layout(channels=DEFAULT_CHANNELS) -> FeatureLayout:
    """The (cached) layout of ``channels``."""
    return FeatureLayout(tuple(channels))


#: The default layout (torque, speed, current).
DEFAULT_LAYOUT = layout(DEFAULT_CHANNELS)


@dataclass(frozen=True)
class PartConditions:
    """What the CNC knows of a part from its program: spindle speed [rad/s], the largest
    feed of its cutting moves [m/s], axial and radial depth [m], the material id, the path
    kind (``PATH_IDS``) and the tool's flute count (for the tooth-passing frequency)."""

    spindle_speed: float
    feed: float
    depth: float
    radial_depth: float
    material_id: int
    path: str
    flutes: int


#: Phase tables (cos, sin of 2 pi f k) kept per (samples, cycles per sample): a scenario's
#: passes share a few lengths and frequencies; each table is 2 x 8 bytes per sample.
PHASE_TABLES_KEPT = 16
_PHASES: dict = {}


def _phase_table(samples: int, cycles_per_sample: float) -> np.ndarray:
    """(2, samples) cos and sin of 2 pi f k, k = 0 ... samples - 1 (least recently used dropped)."""
    key = (samples, cycles_per_sample)
    table = _PHASES.pop(key, None)
    if table is None:
        phase = 2 * np.pi * cycles_per_sample * np.arange(samples)
        table = np.stack([np.cos(phase), np.sin(phase)])
    _PHASES[key] = table
    while len(_PHASES) > PHASE_TABLES_KEPT:
        _PHASES.pop(next(iter(_PHASES)))
    return table


@kernel
def _channel_statistics(signal, rows, cut, tooth, rev, out):  # pragma: no cover - compiled
    """Per row r of ``rows``: over the samples with ``cut[r]`` -- mean, std, rms, peak
    (largest |x|), squared DFT amplitude (2/n |sum_k x_k e^(-i 2 pi f k)|)^2 of the centred
    signal at the tooth frequency (``tooth``: its cos / sin table) and at the spindle
    frequency (``rev``), k counting the cut samples -- and the mean over the other samples
    (0 if none). out (R, 7): mean, std, rms, peak, tooth_energy, air_mean, rev_energy."""
    n_samp = signal.shape[1]
    for r in range(rows.size):
        x = signal[rows[r]]
        mask = cut[r]
        n = 0
        total = 0.0
        squares = 0.0
        peak = 0.0
        air = 0.0
        n_air = 0
        for s in range(n_samp):
            v = x[s]
            if mask[s]:
                n += 1
                total += v
                squares += v * v
                if abs(v) > peak:
                    peak = abs(v)
            else:
                n_air += 1
                air += v
        mean = total / n
        var = 0.0
        t_re = 0.0
        t_im = 0.0
        r_re = 0.0
        r_im = 0.0
        k = 0
        for s in range(n_samp):
            if mask[s]:
                c = x[s] - mean
                var += c * c
                t_re += c * tooth[0, k]
                t_im += c * tooth[1, k]
                r_re += c * rev[0, k]
                r_im += c * rev[1, k]
                k += 1
        scale = 2.0 / max(n, 1)
        out[r, 0] = mean
        out[r, 1] = np.sqrt(var / n)
        out[r, 2] = np.sqrt(squares / n)
        out[r, 3] = peak
        out[r, 4] = (scale * np.hypot(t_re, t_im)) ** 2
        out[r, 5] = air / n_air if n_air > 0 else 0.0
        out[r, 6] = (scale * np.hypot(r_re, r_im)) ** 2


def pass_features(res, rows, part: PartConditions, engaged_time, sample_rate: float,
                  feature_layout: FeatureLayout = DEFAULT_LAYOUT) -> np.ndarray:
    """The features of machines ``rows`` of a pass ``res`` (a ``simulator.PassResult``),
    (len(rows), layout.size), for ``part`` and the tools' ``engaged_time`` [s].

    The engaged samples are the machine's contact samples (the programmed cutting moves if
    it never touched the part); the statistics are one compiled pass over each machine's
    signals (:func:`_channel_statistics`), each row's numbers from that machine's signals only.
    """
    lay = feature_layout
    rows = np.atleast_1d(np.asarray(rows, dtype=np.int64))
    n_samp = res.contact.shape[1]
    tooth = _phase_table(n_samp, part.flutes * part.spindle_speed / (2 * np.pi) / sample_rate)
    rev = _phase_table(n_samp, part.spindle_speed / (2 * np.pi) / sample_rate)
    contact = res.contact[rows]
    cut = np.where(contact.any(axis=1)[:, None], contact, np.asarray(res.programmed_cut, dtype=bool)[None, :])
    out = np.empty((rows.size, lay.size))
    stats = np.empty((rows.size, 7))
    for name in lay.channels:
        _channel_statistics(np.ascontiguousarray(res.signal(name), dtype=float), rows, np.ascontiguousarray(cut),
                            tooth, rev, stats)
        out[:, lay.channel(name)] = stats[:, :5]
        out[:, lay.index(f"{name}.air_mean")] = stats[:, 5]
        out[:, lay.index(f"{name}.rev_energy")] = stats[:, 6]
    known = conditions_vector(part, np.broadcast_to(np.asarray(engaged_time, dtype=float), rows.shape), lay)
    tail = [lay.index(n) for n in PART_CONDITIONS]
    out[:, lay.conditions] = known[:, lay.conditions]
    out[:, tail] = known[:, tail]
    return out


def conditions_vector(part: PartConditions, engaged_time, feature_layout: FeatureLayout = DEFAULT_LAYOUT) -> np.ndarray:
    """(n, layout.size) rows that hold only what the controller knows before a pass (the
    programmed conditions and the tools' engaged times; zeros elsewhere): the reset
    observation of a new tool."""
    lay = feature_layout
    t = np.atleast_1d(np.asarray(engaged_time, dtype=float))
    out = np.zeros((t.size, lay.size))
    out[:, lay.conditions] = np.column_stack([np.full(t.size, v) for v in
                                              (part.spindle_speed, part.feed, part.depth, part.material_id)] + [t])
    out[:, [lay.index(n) for n in PART_CONDITIONS]] = (part.radial_depth, PATH_IDS[part.path])
    return out
