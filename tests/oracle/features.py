"""The numpy pass features of cnc-gym 0.1: the test oracle of ``features.pass_features``."""

import numpy as np

from cnc_gym.machine.features import DEFAULT_LAYOUT, PART_CONDITIONS, FeatureLayout, PartConditions, conditions_vector


def _amplitude2(centred: np.ndarray, cycles_per_sample: float) -> np.ndarray:
    """Squared DFT amplitude (2/n |sum x e^{-i 2 pi f k}|)^2 of each row at one frequency."""
    n = centred.shape[1]
    phase = 2 * np.pi * cycles_per_sample * np.arange(n)
    # row-wise reductions (not BLAS): a row's sum does not depend on the other rows
    amp = 2.0 / max(n, 1) * np.hypot((centred * np.cos(phase)).sum(axis=1), (centred * np.sin(phase)).sum(axis=1))
    return amp**2


def pass_features(res, rows, part: PartConditions, engaged_time, sample_rate: float,
                  feature_layout: FeatureLayout = DEFAULT_LAYOUT) -> np.ndarray:
    """The features of machines ``rows`` of a pass ``res`` (a ``simulator.PassResult``),
    (len(rows), layout.size), for ``part`` and the tools' ``engaged_time`` [s].

    Machines with the same engagement pattern are computed together; each row's numbers
    depend on that machine's signals only.
    """
    lay = feature_layout
    rows = np.atleast_1d(np.asarray(rows, dtype=int))
    f_tp = part.flutes * part.spindle_speed / (2 * np.pi)
    f_rev = part.spindle_speed / (2 * np.pi)
    out = np.empty((rows.size, lay.size))
    masks: dict[bytes, list[int]] = {}
    for j, r in enumerate(rows):
        cut = res.contact[r] if res.contact[r].any() else res.programmed_cut
        masks.setdefault(np.packbits(cut).tobytes() + bytes([cut.size % 8]), []).append(j)
    for members in masks.values():
        sel = rows[members]
        cut = res.contact[sel[0]] if res.contact[sel[0]].any() else res.programmed_cut
        air = ~cut
        for name in lay.channels:
            signal = res.signal(name)
            sig = signal[sel][:, cut]
            mean = sig.mean(axis=1)
            centred = sig - mean[:, None]
            s = lay.channel(name)
            out[members, s] = np.column_stack(
                [mean, sig.std(axis=1), np.sqrt(np.mean(sig**2, axis=1)), np.abs(sig).max(axis=1),
                 _amplitude2(centred, f_tp / sample_rate)])
            out[members, lay.index(f"{name}.air_mean")] = signal[sel][:, air].mean(axis=1) if air.any() else 0.0
            out[members, lay.index(f"{name}.rev_energy")] = _amplitude2(centred, f_rev / sample_rate)
    known = conditions_vector(part, np.broadcast_to(np.asarray(engaged_time, dtype=float), rows.shape), lay)
    tail = [lay.index(n) for n in PART_CONDITIONS]
    out[:, lay.conditions] = known[:, lay.conditions]
    out[:, tail] = known[:, tail]
    return out
