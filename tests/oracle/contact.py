"""The numpy engagement moments of cnc-gym 0.1 (edge points by numpy broadcasting, table
lookup by fancy indexing, weighted flute tables, the dict of tables): the test oracle of
``contact.engagement_moments``. Its edge points run in float64 (0.1 ran them in float32,
``contact.POINT_DTYPE``; the compiled core runs float64), so the two agree to rounding."""

from dataclasses import dataclass, field

import numpy as np

from cnc_gym.process import contact
from cnc_gym.process.contact import TABLE_COUNTS_PER_REV, EdgeCloud, EngagementMoments, EngagementProfile, _batched, _flute_weights

ORACLE_DTYPE = np.float64


def _engage(profile, cloud, feed_per_tooth, spindle_angle, position=None, per_flute=False):
    """``contact.engage_points``'s points in float64; with ``per_flute`` also the (5, N, S, F)
    moments of each flute's points (0.1's grouping of the flute-major points)."""
    eng = contact._engage(profile, cloud, feed_per_tooth, spindle_angle, position, dtype=ORACLE_DTYPE)
    if not per_flute:
        return eng
    weight = eng.engaged.astype(ORACLE_DTYPE)
    sin_phi, cos_phi = np.sin(eng.phi), np.cos(eng.phi)
    w_sin = weight * sin_phi
    products = (weight, w_sin, weight * cos_phi, w_sin * sin_phi, w_sin * cos_phi)
    split = eng.phi.shape[:-1] + (cloud.flutes, cloud.slices)
    return eng, np.stack([np.einsum("...fl->...f", p.reshape(split)) for p in products]).astype(float)


@dataclass
class MomentTables:
    """Moment tables kept between calls (e.g. the passes of a simulation).

    ``tables`` maps a profile's depth row (bytes) to its (5, angles) table and may be shared
    by machines; ``usage[k]`` counts, per machine k, the samples each profile has served, so
    that whether machine k reads a table depends on machine k's history only. The per-flute
    tables of the flute path (:func:`engagement_moments` with ``flute_chip``/``flute_wear``)
    live in the same dict under the key ``("flutes", row bytes)``, as (5, F, angles) arrays.
    """

    n_machines: int
    tables: dict = field(default_factory=dict)
    usage: list = field(default_factory=list)

    def __post_init__(self) -> None:
        self.usage = [dict() for _ in range(self.n_machines)]


#: Rows of the 5 moments (S0, S_s, S_c, S_ss, S_sc) the flute terms weigh: the chip load
#: multiplies (S_s, S_sc, S_ss), the extra flank wear (S0, S_s, S_c).
_CHIP_ROWS = [1, 4, 3]
_WEAR_ROWS = [0, 1, 2]


def engagement_moments(profile: EngagementProfile, cloud: EdgeCloud, feed_per_tooth, spindle_angle, position,
                       counts_per_rev: int = TABLE_COUNTS_PER_REV, chunk: int = 8192,
                       cache: MomentTables | None = None, flute_chip=None, flute_wear=None) -> EngagementMoments:
    """The engagement moments of every sample, with tables for profiles that recur.

    The moments depend only on the profile and the spindle angle, with period 2 pi / N (the
    flutes are alike). A profile that recurs over many samples -- steady cutting, where every
    grid cell of travel sees the same material -- is evaluated once by :func:`engage_points`
    on ``counts_per_rev / N`` spindle angles per tooth period; its samples read the moments at
    their angle quantised to ``counts_per_rev`` counts per revolution. Profiles used by fewer
    samples than a table has angles are evaluated point by point. Identical profiles are
    found across positions and machines by comparing their depth rows. With ``cache``, tables
    and per-machine usage carry over between calls.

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
    recurring profile's table holds each flute's moments over one tooth period (the same
    edge-point evaluation as the plain table), which covers a revolution, and the weighted
    sums are read from per-machine tables of sum_j w_j T_(j+m) for the m-th tooth period.
    Without them (None or all zero) ``flute_terms`` is None and nothing else changes.
    """
    n, m, bins = profile.depth.shape
    f_z = _batched(n, "feed_per_tooth", feed_per_tooth, ())
    theta = _batched(n, "spindle_angle", spindle_angle, ())
    position = _batched(n, "position", position, (), dtype=np.int64)
    n_flutes = cloud.flutes
    chip = _flute_weights("flute_chip", flute_chip, n, n_flutes, nonnegative=False)
    wear = _flute_weights("flute_wear", flute_wear, n, n_flutes, nonnegative=True)
    flutes_differ = (chip is not None and np.any(chip != 0)) or (wear is not None and np.any(wear != 0))
    if flutes_differ:
        chip = np.zeros((n, n_flutes)) if chip is None else np.array(chip)
        wear = np.zeros((n, n_flutes)) if wear is None else np.array(wear)
    per_tooth = max(int(counts_per_rev) // cloud.flutes, 1)
    rows = np.ascontiguousarray(profile.depth.reshape(n * m, bins))
    # identical depth rows = identical profiles, compared byte for byte (exact, batch-independent)
    as_bytes = rows.view(np.dtype((np.void, rows.dtype.itemsize * bins))).ravel()
    unique_rows, profile_id = np.unique(as_bytes, return_inverse=True)
    profile_id = profile_id.ravel()
    sample_profile = profile_id.reshape(n, m)[np.arange(n)[:, None], position]  # (N, S)
    # table or not is decided per machine, from that machine's own samples: a machine's
    # result must not depend on the other machines of the batch
    n_unique = unique_rows.size
    usage = np.bincount((np.arange(n)[:, None] * n_unique + sample_profile).ravel(),
                        minlength=n * n_unique).reshape(n, n_unique)
    first_row = np.zeros(n_unique, dtype=np.int64)
    first_row[profile_id[::-1]] = np.arange(profile_id.size)[::-1]  # a representative row
    keys = None
    if cache is not None:
        if cache.n_machines != n:
            raise ValueError(f"cache holds {cache.n_machines} machines, the profile {n}")
        keys = [rows[r].tobytes() for r in first_row]
        for k in range(n):
            seen = cache.usage[k]
            for u in np.flatnonzero(usage[k]):
                seen[keys[u]] = seen.get(keys[u], 0) + int(usage[k, u])
            usage[k] = [seen.get(key, 0) for key in keys]
    tabled_for = usage >= per_tooth  # (N, U)
    moments = np.empty((5, n, theta.shape[1]))
    terms = np.zeros((6, n, theta.shape[1])) if flutes_differ else None
    if tabled_for.any():
        chosen = np.flatnonzero(tabled_for.any(axis=0))
        table = np.empty((5, chosen.size, per_tooth))
        # flute_table[:, i, j, c]: flute j's moments at count c of the tooth period
        flute_table = np.empty((5, chosen.size, n_flutes, per_tooth)) if flutes_differ else None
        missing_plain = np.ones(chosen.size, bool)
        missing_flute = np.full(chosen.size, flutes_differ)
        if cache is not None:
            for i, u in enumerate(chosen):
                if keys[u] in cache.tables:
                    table[:, i] = cache.tables[keys[u]]
                    missing_plain[i] = False
                if flutes_differ and ("flutes", keys[u]) in cache.tables:
                    flute_table[:, i] = cache.tables[("flutes", keys[u])]
                    missing_flute[i] = False
        missing = np.flatnonzero(missing_plain | missing_flute)
        reps = rows[first_row[chosen[missing]]]
        grid = np.arange(per_tooth) * (2 * np.pi / cloud.flutes / per_tooth)
        sub = EngagementProfile(profile.angles, reps[None], (np.zeros((1, missing.size, 2)),) * 2,
                                *(np.zeros((1, missing.size)),) * 3, np.zeros((1, missing.size), bool))
        step = max(chunk // per_tooth, 1)
        for c0 in range(0, missing.size, step):
            ids = np.arange(c0, min(c0 + step, missing.size))
            pos = np.repeat(ids, per_tooth)[None]
            out = _engage(sub, cloud, np.ones(pos.shape), np.tile(grid, ids.size)[None], pos, per_flute=flutes_differ)
            eng, per = out if flutes_differ else (out, None)
            for a, i in enumerate(missing[ids]):
                if missing_plain[i]:
                    table[:, i] = eng.moments[:, 0].reshape(5, ids.size, per_tooth)[:, a]
                if flutes_differ and missing_flute[i]:
                    flute_table[:, i] = per[:, 0].reshape(5, ids.size, per_tooth, n_flutes)[:, a].transpose(0, 2, 1)
        if cache is not None:
            for i in missing:
                if missing_plain[i]:
                    cache.tables[keys[chosen[i]]] = table[:, i].copy()
                if flutes_differ and missing_flute[i]:
                    cache.tables[("flutes", keys[chosen[i]])] = flute_table[:, i].copy()
        slot = np.full(n_unique, -1)
        slot[chosen] = np.arange(chosen.size)
        which = slot[sample_profile]
        use_table = tabled_for[np.arange(n)[:, None], sample_profile]
        flat_tables = table.reshape(5, -1)
        if flutes_differ:
            weighted, pair_of, threshold = _weighted_flute_tables(flute_table, chip, wear, which, use_table,
                                                                  None if cache is None else cache.tables,
                                                                  None if cache is None else [keys[u] for u in chosen])
            flat_weighted = weighted.reshape(6, -1)
            counts = per_tooth * n_flutes
        step = max(chunk // n, 256)  # (N, step) temporaries stay in cache
        for c0 in range(0, theta.shape[1], step):
            sl = slice(c0, c0 + step)
            reduced = np.mod(theta[:, sl], 2 * np.pi / cloud.flutes)
            count = np.rint(reduced * (per_tooth * cloud.flutes / (2 * np.pi)))
            flat = np.where(use_table[:, sl], which[:, sl] * per_tooth + np.mod(count.astype(np.int64), per_tooth), 0)
            for j in range(5):
                moments[j, :, sl] = np.where(use_table[:, sl], np.take(flat_tables[j], flat), 0.0)
            if flutes_differ and use_table[:, sl].any():
                # tooth period m of the count (mod F): theta = (m per_tooth + c) counts, c in [0, per_tooth)
                tooth = np.rint((np.mod(theta[:, sl], 2 * np.pi) - reduced) * (n_flutes / (2 * np.pi))).astype(np.int64)
                tooth = np.mod(tooth + (count >= per_tooth), n_flutes)
                within = np.mod(count.astype(np.int64), per_tooth)
                on = use_table[:, sl]
                everywhere = on.all()
                pair = pair_of[np.arange(n)[:, None], which[:, sl] if everywhere else np.where(on, which[:, sl], 0)]
                wflat = pair * counts + tooth * per_tooth + within
                for j in range(6):
                    got = np.take(flat_weighted[j], wflat)
                    terms[j, :, sl] = got if everywhere else np.where(on, got, 0.0)
                # a flute whose chip load would go negative takes none: add sum_j (dc'_j - dc_j) S_j
                fz = f_z[:, sl]
                clipped = on & (fz > 0.0) & (fz < threshold[:, None])
                if clipped.any():
                    k_idx, s_idx = np.nonzero(clipped)
                    extra = np.maximum(-fz[clipped][:, None] - chip[k_idx], 0.0)  # (C, F)
                    flute = np.mod(np.arange(n_flutes) + tooth[clipped][:, None], n_flutes)
                    per_flute = flute_table[:, which[:, sl][clipped][:, None], flute, within[clipped][:, None]]
                    terms[0:3, k_idx, c0 + s_idx] += np.einsum("rcf,cf->rc", per_flute[_CHIP_ROWS], extra)
    else:
        use_table = np.zeros(theta.shape, dtype=bool)
    direct = ~use_table
    if direct.any():
        # machines with the same profiles, angles, feeds and table choices get the same
        # moments: evaluate one of them (e.g. the identical parts of a vector env's machines)
        signature = {}
        for k in range(n):
            arrays = (profile_id.reshape(n, m)[k], theta[k], f_z[k], position[k], direct[k])
            if flutes_differ:
                arrays += (chip[k], wear[k])
            key = b"".join(np.ascontiguousarray(a).tobytes() for a in arrays)
            signature.setdefault(key, []).append(k)
        twins = {members[0]: members[1:] for members in signature.values()}
        for k in twins:  # samples of rare profiles, point by point
            cols = np.flatnonzero(direct[k])
            for c0 in range(0, cols.size, chunk):
                sel = cols[c0 : c0 + chunk]
                one = EngagementProfile(profile.angles, profile.depth[k : k + 1],
                                        (profile.feed_frame[0][k : k + 1], profile.feed_frame[1][k : k + 1]),
                                        *(np.zeros((1, m)),) * 3, np.zeros((1, m), bool))
                out = _engage(one, cloud, f_z[k : k + 1, sel], theta[k : k + 1, sel], position[k : k + 1, sel],
                              per_flute=flutes_differ)
                eng, per = out if flutes_differ else (out, None)
                moments[:, k, sel] = eng.moments[:, 0]
                if flutes_differ:
                    load = np.maximum(chip[k], -f_z[k, sel][:, None])  # dc'_j = max(dc_j, -f_z), (S, F)
                    terms[0:3, k, sel] = np.einsum("rsf,sf->rs", per[_CHIP_ROWS, 0], load)
                    terms[3:6, k, sel] = np.einsum("rsf,f->rs", per[_WEAR_ROWS, 0], wear[k])
            for twin in twins[k]:
                moments[:, twin, cols] = moments[:, k, cols]
                if flutes_differ:
                    terms[:, twin, cols] = terms[:, k, cols]
    moments *= (f_z > 0.0)[None]
    if flutes_differ:
        terms *= (f_z > 0.0)[None]
    e_f, e_n = profile.feed_frame
    gather = (np.arange(n)[:, None], position)
    return EngagementMoments(np.array(f_z, dtype=float), cloud.dz, moments, (e_f[gather], e_n[gather]), terms)


#: Weighted flute tables kept between calls, least recently used dropped first: 6 x 4096
#: float64 (196 kB) each, so 256 are ~50 MB -- the recurring profiles of a few hundred tools.
WEIGHTED_TABLES_KEPT = 256


def _weighted_flute_tables(flute_table, chip, wear, which, use_table, store=None, profile_keys=None):
    """Per-(machine, profile) tables of the weighted flute sums over a revolution.

    ``weighted[:, p, m, c]`` = sum_j w_j T_(j+m) mod F [c] for the pair p = (machine k,
    profile), rows 0-2 with w = dc of machine k on (S_s, S_sc, S_ss), rows 3-5 with w = delta
    on (S0, S_s, S_c): flute j in tooth period m is flute j + m in period 0. Returns
    (weighted (6, P, F, per_tooth), pair_of (N, profiles) -> p, clip threshold (N,) = -min dc).
    With ``store`` (the cache's tables) and the profiles' keys, a pair's table is kept under
    its profile and the machine's weights (a tool's runout and chips change rarely) and reused.
    """
    n, n_flutes = chip.shape
    n_profiles = flute_table.shape[1]
    used = np.zeros((n, n_profiles), bool)
    used[np.nonzero(use_table)[0], which[use_table]] = True
    k_pair, u_pair = np.nonzero(used)
    pair_of = np.zeros((n, n_profiles), dtype=np.int64)
    pair_of[k_pair, u_pair] = np.arange(k_pair.size)
    weighted = np.empty((6, k_pair.size) + flute_table.shape[2:])
    todo = np.arange(k_pair.size)
    if store is not None:
        kept = store.setdefault("weighted", {})  # least recently used first
        pair_keys = [(profile_keys[u], chip[k].tobytes(), wear[k].tobytes()) for k, u in zip(k_pair, u_pair)]
        hit = np.array([key in kept for key in pair_keys], dtype=bool)
        for p in np.flatnonzero(hit):
            weighted[:, p] = kept[pair_keys[p]] = kept.pop(pair_keys[p])
        todo = np.flatnonzero(~hit)
    if todo.size:
        # R[m, i] = w[(i - m) mod F]: sum_j w_j T_(j+m) = sum_i w_(i-m) T_i
        shift = np.mod(np.arange(n_flutes)[None, :] - np.arange(n_flutes)[:, None], n_flutes)
        tables = flute_table[:, u_pair[todo]]  # (5, P, F, per_tooth)
        kk = k_pair[todo]
        weighted[:, todo] = np.concatenate([
            np.einsum("pmi,rpic->rpmc", chip[kk][:, shift], tables[_CHIP_ROWS]),
            np.einsum("pmi,rpic->rpmc", wear[kk][:, shift], tables[_WEAR_ROWS]),
        ])
        if store is not None:
            for p in todo:
                kept[pair_keys[p]] = weighted[:, p].copy()
            while len(kept) > WEIGHTED_TABLES_KEPT:  # new tools keep coming: forget the oldest
                kept.pop(next(iter(kept)))
    return weighted, pair_of, -chip.min(axis=1)
