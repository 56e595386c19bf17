"""Engagement moments of a pass from the tables: ``engagement_lookup`` (the per-machine lookup the
simulator runs, with combined tables for shared tools) and ``engagement_moments``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.jit import inner, kernel
from cnc_gym.process.contact.engagement import EngagementMoments, EngagementProfile
from cnc_gym.process.contact.moments import (
    TABLE_COUNTS_PER_REV,
    MomentTables,
    _cloud_arrays,
    _flute_weights,
    _point_sums,
    _profile_index,
)
from cnc_gym.process.contact.tool import EdgeCloud
from cnc_gym.process.contact.zmap import _batched


@dataclass(frozen=True, eq=False)
class EngagementLookup:
    """What the compiled lookup of every sample's moments needs (:func:`engagement_lookup`):
    ``args``, the arrays of ``_sample_moments``'s signature up to its outputs; the samples'
    feed per tooth (N, S), profile positions (N, S), the points' dz, the profiles' feed
    frames and whether the flutes differ. :func:`engagement_moments` evaluates it into an
    :class:`EngagementMoments`; ``cutting.lookup_forces`` goes on to the forces in the same
    compiled pass."""

    args: tuple
    feed_per_tooth: np.ndarray
    position: np.ndarray
    dz: float
    feed_frame: tuple
    flutes_differ: bool

    @property
    def shape(self) -> tuple[int, int]:
        return self.feed_per_tooth.shape


def engagement_moments(profile: EngagementProfile, cloud: EdgeCloud, feed_per_tooth, spindle_angle, position,
                       counts_per_rev: int = TABLE_COUNTS_PER_REV, cache: MomentTables | None = None,
                       flute_chip=None, flute_wear=None) -> EngagementMoments:
    """The engagement moments of every sample (:func:`engagement_lookup`, then the compiled
    :func:`_sample_moments`)."""
    lookup = engagement_lookup(profile, cloud, feed_per_tooth, spindle_angle, position, counts_per_rev, cache,
                               flute_chip, flute_wear)
    n, n_samp = lookup.shape
    moments = np.empty((5, n, n_samp))
    terms = np.empty((6, n, n_samp)) if lookup.flutes_differ else np.zeros((6, 0, 0))
    _sample_moments(*lookup.args, moments, terms)
    return EngagementMoments(np.array(lookup.feed_per_tooth, dtype=float), lookup.dz, moments, lookup.feed_frame,
                             terms if lookup.flutes_differ else None, frame_index=lookup.position)


def engagement_lookup(profile: EngagementProfile, cloud: EdgeCloud, feed_per_tooth, spindle_angle, position,
                      counts_per_rev: int = TABLE_COUNTS_PER_REV, cache: MomentTables | None = None,
                      flute_chip=None, flute_wear=None) -> EngagementLookup:
    """The lookup of the engagement moments of every sample, with tables for profiles that
    recur (evaluated by :func:`engagement_moments` or ``cutting.lookup_forces``).

    The moments depend only on the profile and the spindle angle, with period 2 pi / N (the
    flutes are alike). A profile that recurs over many samples -- steady cutting, where every
    grid cell of travel sees the same material -- is evaluated once (the edge points of
    :func:`engage_points`, in float64, by the compiled :func:`_build_tables`) on
    ``counts_per_rev / N`` spindle angles per tooth period; its samples read the moments at
    their angle quantised to ``counts_per_rev`` counts per revolution. Profiles used by fewer
    samples than a table has angles are evaluated point by point. Identical profiles are
    found across positions and machines by comparing their depth rows. With ``cache``, tables
    and per-machine usage carry over between calls. The per-sample work is the compiled
    :func:`_sample_moments`.

    Flutes that differ (optional, each (N, F) or (F,) for all machines, F = cloud.flutes):

    * ``flute_chip`` dc_j [m]: chip-load change of flute j, h_j = max(f_z + dc_j, 0) sin(phi)
      (radial runout, Kline & DeVor 1983; see :func:`runout_chip_load`);
    * ``flute_wear`` delta_j [m], >= 0: extra flank wear of flute j on top of the tool's VB
      (a chipped flute).

    With any of them non-zero the result carries ``flute_terms`` (6, N, S) =
    (sum_j dc'_j S_s,j, sum_j dc'_j S_sc,j, sum_j dc'_j S_ss,j, sum_j delta_j S0_j,
    sum_j delta_j S_s,j, sum_j delta_j S_c,j), S_.,j being the moments of flute j's points and
    dc'_j = max(dc_j, -f_z) (a flute never takes a negative chip); ``moments`` stay those of
    identical flutes. Flute j at spindle angle theta is flute 0 at theta + 2 pi j / F: a
    recurring profile's table holds each flute's moments over one tooth period, which covers
    a revolution: in the m-th tooth period flute j reads the table's flute (j + m) mod F, and
    the weighted sums are formed per sample.
    Without them (None or all zero) ``flute_terms`` is None and nothing else changes.
    """
    n, m, bins = profile.depth.shape
    f_z = _batched(n, "feed_per_tooth", feed_per_tooth, ())
    theta = _batched(n, "spindle_angle", spindle_angle, ())
    position = _batched(n, "position", position, (), dtype=np.int64)
    if np.any(f_z < 0):
        raise ValueError(f"feed_per_tooth must be non-negative, got min {f_z.min()}")
    if np.any(position < 0) or np.any(position >= m):
        raise ValueError(f"position indices must lie in [0, {m}), got [{position.min()}, {position.max()}]")
    n_flutes = cloud.flutes
    chip = _flute_weights("flute_chip", flute_chip, n, n_flutes, nonnegative=False)
    wear = _flute_weights("flute_wear", flute_wear, n, n_flutes, nonnegative=True)
    flutes_differ = bool((chip is not None and np.any(chip != 0)) or (wear is not None and np.any(wear != 0)))
    chip = np.zeros((n, n_flutes)) if chip is None else np.ascontiguousarray(chip, dtype=float)
    wear = np.zeros((n, n_flutes)) if wear is None else np.ascontiguousarray(wear, dtype=float)
    per_tooth = max(int(counts_per_rev) // n_flutes, 1)
    step = float(profile.angles[1] - profile.angles[0])
    rows, first_row, profile_id, keys = _profile_index(profile, cloud, per_tooth)
    tables = MomentTables(n) if cache is None else cache
    if tables.n_machines != n:
        raise ValueError(f"cache holds {tables.n_machines} machines, the profile {n}")
    ids = tables.profile_ids(keys)
    # table or not is decided per machine, from that machine's own samples (and history)
    n_unique = first_row.size
    shared = n > 1 and position.strides[0] == 0 and profile.depth.strides[0] == 0  # one part, broadcast
    if shared:
        usage = np.broadcast_to(np.bincount(profile_id[position[0]], minlength=n_unique), (n, n_unique)).copy()
    else:
        sample_profile = profile_id[np.arange(n)[:, None] * m + position]
        usage = np.bincount((np.arange(n)[:, None] * n_unique + sample_profile).ravel(),
                            minlength=n * n_unique).reshape(n, n_unique)
    this_call = usage.copy()
    for k in range(n):
        usage[k] = tables.add_usage(k, ids, usage[k])
    tabled_for = usage >= per_tooth  # (N, U)
    slot_of = np.full(n_unique, -1, dtype=np.int64)
    chosen = np.flatnonzero(tabled_for.any(axis=0))
    if chosen.size:
        slot_of[chosen] = tables.slots(ids[chosen], [keys[u] for u in chosen], rows[first_row[chosen]], cloud,
                                       per_tooth, step)
    machine_slot = np.where(tabled_for, slot_of[None, :], -1)  # (N, U): the slot machine k reads, -1: points
    owner = tables._shared
    if chosen.size:
        store, plain = owner.store, owner.plain
    else:
        store, plain = np.zeros((0, per_tooth, n_flutes, 5)), np.zeros((0, per_tooth, 5))
    f_z = np.ascontiguousarray(f_z, dtype=float)
    combo_of, combined = _combined_tables(store, machine_slot, this_call, f_z, chip, wear, flutes_differ)
    args = (store, plain, machine_slot, profile_id, np.ascontiguousarray(position), m, rows, 1.0 / step,
            *_cloud_arrays(cloud)[:5], f_z, np.ascontiguousarray(theta, dtype=float), chip, wear, flutes_differ,
            combo_of, combined)
    return EngagementLookup(args, f_z, np.ascontiguousarray(position), cloud.dz, profile.feed_frame, flutes_differ)


#: A machine's table is combined with its flutes' weights (``_combined_tables``) when it
#: serves at least this many of the call's samples per count of a revolution (F T counts).
COMBINE_SHARE = 0.5


def _combined_tables(store, machine_slot, this_call, f_z, chip, wear, flutes_differ):
    """(combo_of (N, U), combined (H, F T, 11)): for the tables a machine reads with many
    samples in this call, the moments and flute terms of every count of a revolution,
    weighted by that machine's flutes once instead of once per sample (``_combine``).

    Exact: the same sums in the same order as the per-sample path, read only at samples
    whose chips are not clipped (f_z >= max_j(-dc_j), so that max(dc_j, -f_z) = dc_j; the
    ends of a segment, where the feed ramps, read per sample), like the tables with fewer
    samples."""
    n, n_unique = machine_slot.shape
    combo_of = np.full((n, n_unique), -1, np.int64)
    if not flutes_differ or store.shape[0] == 0:
        return combo_of, np.zeros((0, 1, 11))
    per_tooth, n_flutes = store.shape[1], store.shape[2]
    hot = (machine_slot >= 0) & (this_call >= COMBINE_SHARE * per_tooth * n_flutes)
    rows_k, cols_u = np.nonzero(hot)
    combo_of[rows_k, cols_u] = np.arange(rows_k.size)
    combined = np.empty((rows_k.size, per_tooth * n_flutes, 11))
    if rows_k.size:
        _combine(store, machine_slot[rows_k, cols_u], rows_k, chip, wear, combined)
    return combo_of, combined


@kernel
def _combine(store, slots, machines, chip, wear, out):  # pragma: no cover - compiled
    """out[h, tooth T + c] = the 5 moments and 6 flute terms of table ``slots[h]`` read by
    machine ``machines[h]`` at count c of tooth period ``tooth`` (``_sample_moments``'s sums,
    unclipped chips)."""
    per_tooth, n_flutes = store.shape[1], store.shape[2]
    for h in range(slots.size):
        slot, k = slots[h], machines[h]
        for tooth in range(n_flutes):
            for within in range(per_tooth):
                row = out[h, tooth * per_tooth + within]
                for j in range(5):
                    total = 0.0
                    for f in range(n_flutes):
                        total += store[slot, within, f, j]
                    row[j] = total
                c_s = 0.0
                c_sc = 0.0
                c_ss = 0.0
                w_0 = 0.0
                w_s = 0.0
                w_c = 0.0
                for j in range(n_flutes):
                    f = j + tooth if j + tooth < n_flutes else j + tooth - n_flutes
                    dc = chip[k, j]
                    c_s += dc * store[slot, within, f, 1]
                    c_sc += dc * store[slot, within, f, 4]
                    c_ss += dc * store[slot, within, f, 3]
                    w = wear[k, j]
                    w_0 += w * store[slot, within, f, 0]
                    w_s += w * store[slot, within, f, 1]
                    w_c += w * store[slot, within, f, 2]
                row[5] = c_s
                row[6] = c_sc
                row[7] = c_ss
                row[8] = w_0
                row[9] = w_s
                row[10] = w_c


@kernel
def _sample_moments(store, plain, machine_slot, profile_id, position, m, rows, inv_step, offset, sin_o, cos_o, z,
                    flute, f_z, theta, chip, wear, flutes_differ, combo_of, combined, moments,
                    terms):  # pragma: no cover - compiled
    """The moments (5, N, S) and, with ``flutes_differ``, the flute terms (6, N, S) of every
    sample (``engagement_moments``).

    Sample (k, s) is at position p = position[k, s]; its profile u = profile_id[k m + p]
    (the distinct depth rows ``rows``). With a table (``machine_slot[k, u]`` >= 0) it reads,
    at spindle angle theta the revolution's count c = rint(theta / (2 pi / (F T))) mod F T,
    i.e. count c mod T of the tooth-period table in tooth period m = c // T: the flutes' sums
    ``plain`` when the flutes are alike, else each flute's moments ``store`` -- in tooth
    period m, flute j's points are the table's flute (j + m) mod F. Without a table it
    evaluates the edge points of its profile at theta (:func:`_point_sums`). Moments = the
    sums over the flutes; flute terms: rows 0-2 = sum_j max(dc_j, -f_z) (S_s, S_sc, S_ss)_j
    (a flute never takes a negative chip), rows 3-5 = sum_j delta_j (S0, S_s, S_c)_j.
    f_z <= 0: all zero. A table combined with machine k's flute weights
    (``combo_of[k, u]`` >= 0, :func:`_combined_tables`) gives all eleven at once."""
    n, n_samp = theta.shape
    acc = np.empty((chip.shape[1], 5))
    buf = np.empty((11, LOOKUP_BLOCK))
    unclipped = _unclipped(chip)
    for k in range(n):
        for s0 in range(0, n_samp, LOOKUP_BLOCK):
            count = min(LOOKUP_BLOCK, n_samp - s0)
            _moments_block(k, s0, count, store, plain, machine_slot, profile_id, position, m, rows, inv_step, offset,
                           sin_o, cos_o, z, flute, f_z, theta, chip, wear, flutes_differ, combo_of, combined, unclipped,
                           acc, buf)
            for j in range(5):
                for b in range(count):
                    moments[j, k, s0 + b] = buf[j, b]
            if flutes_differ:
                for j in range(6):
                    for b in range(count):
                        terms[j, k, s0 + b] = buf[5 + j, b]


#: Samples a shared per-sample body handles per call (a call passes ~25 arrays: per sample,
#: their reference counting would cost more than the lookup).
LOOKUP_BLOCK = 64


@inner
def _unclipped(chip):  # pragma: no cover - compiled
    """(N,) the feed above which no chip of machine k is clipped: max_j(-dc_j, 0)."""
    out = np.zeros(chip.shape[0])
    for k in range(chip.shape[0]):
        for j in range(chip.shape[1]):
            out[k] = max(out[k], -chip[k, j])
    return out


@inner
def _moments_block(k, s0, count, store, plain, machine_slot, profile_id, position, m, rows, inv_step, offset, sin_o,
                   cos_o, z, flute, f_z, theta, chip, wear, flutes_differ, combo_of, combined, unclipped, acc,
                   buf):  # pragma: no cover - compiled
    """Samples s0 .. s0 + count - 1 of machine k (:func:`_sample_moments`): buf[0:5, b] =
    the moments of sample s0 + b, buf[5:11, b] its flute terms (written only when
    ``flutes_differ``); ``acc`` (F, 5) scratch. (Rows by quantity: the force loop that
    reads them vectorises.)"""
    n_flutes = chip.shape[1]
    per_tooth = plain.shape[1]
    rev = per_tooth * n_flutes
    to_count = rev / (2 * np.pi)
    inv_rev = 1.0 / rev
    inv_per_tooth = 1.0 / per_tooth
    for b in range(count):
        s = s0 + b
        fz = f_z[k, s]
        row = k * m + position[k, s]
        slot = machine_slot[k, profile_id[row]]
        if not fz > 0.0:  # no feed, no chip
            for j in range(11):
                buf[j, b] = 0.0
            continue
        if slot >= 0:
            # the count of the revolution nearest to theta: rint(theta F T / 2 pi) mod F T, then
            # its tooth period and count within, exactly, by float products and one correction
            # each (an fmod of a large angle, or an integer division, costs ~15-20 ns here,
            # as much as the rest of a sample's lookup)
            whole = np.rint(theta[k, s] * to_count)
            count_rev = np.int64(whole - np.floor(whole * inv_rev) * rev)  # exact integers < 2^53
            if count_rev >= rev:
                count_rev -= rev
            elif count_rev < 0:
                count_rev += rev
            tooth = np.int64(count_rev * inv_per_tooth)
            within = count_rev - tooth * per_tooth
            if within >= per_tooth:
                tooth += 1
                within -= per_tooth
            elif within < 0:
                tooth -= 1
                within += per_tooth
            if not flutes_differ:  # one cache line: the flutes' sums
                for j in range(5):
                    buf[j, b] = plain[slot, within, j]
                continue
            h = combo_of[k, profile_id[row]]
            if h >= 0 and fz >= unclipped[k]:
                at = tooth * per_tooth + within
                for j in range(11):
                    buf[j, b] = combined[h, at, j]
                continue
            for f in range(n_flutes):  # (copied, not a view: no reference counting per sample)
                for j in range(5):
                    acc[f, j] = store[slot, within, f, j]
        else:  # every flute's own points: no table rotation
            tooth = 0
            _point_sums(rows[row], inv_step, offset, sin_o, cos_o, z, flute, fz, theta[k, s], acc)
        for j in range(5):
            total = 0.0
            for f in range(n_flutes):
                total += acc[f, j]
            buf[j, b] = total
        if flutes_differ:
            c_s = 0.0
            c_sc = 0.0
            c_ss = 0.0
            w_0 = 0.0
            w_s = 0.0
            w_c = 0.0
            for j in range(n_flutes):
                f = j + tooth if j + tooth < n_flutes else j + tooth - n_flutes
                dc = max(chip[k, j], -fz)
                c_s += dc * acc[f, 1]
                c_sc += dc * acc[f, 4]
                c_ss += dc * acc[f, 3]
                w = wear[k, j]
                w_0 += w * acc[f, 0]
                w_s += w * acc[f, 1]
                w_c += w * acc[f, 2]
            buf[5, b] = c_s
            buf[6, b] = c_sc
            buf[7, b] = c_ss
            buf[8, b] = w_0
            buf[9, b] = w_s
            buf[10, b] = w_c
