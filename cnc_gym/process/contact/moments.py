"""Moment tables: the engaged chip's moments per immersion profile and spindle angle, tabulated
once per tool (``MomentTables``), with the runout chip load per flute (``runout_chip_load``).
"""

from __future__ import annotations

import weakref

import numpy as np

from cnc_gym._util.jit import inner, kernel
from cnc_gym._util.validation import positive_int
from cnc_gym.process.contact.engagement import EngagementProfile
from cnc_gym.process.contact.tool import TWO_PI, EdgeCloud

#: Spindle-angle resolution of the tabulated moments: 2^12 counts per revolution (0.088 deg),
#: that of a 1024-line spindle encoder read in quadrature.
TABLE_COUNTS_PER_REV = 2**12


class MomentTables:
    """Moment tables kept between calls (e.g. the passes of a simulation).

    Every profile seen gets an id (``ids``: its key -- the edge cloud's slicing, the counts
    per tooth period T and the depth row, bytes -- to a number); a recurring profile's
    table holds, for each of the T counts of a tooth period, each flute's five moments:
    ``table_store[slot]`` is (T, F, 5), ``tables`` maps the key to the slot. Ids and tables
    may be shared by machines (``shared``: the MomentTables whose store to use);
    ``usage[k]`` (an int array over the ids) counts, per machine k, the samples each
    profile has served, so that whether machine k reads a table depends on machine k's
    history only.
    """

    def __init__(self, n_machines: int, shared: "MomentTables | None" = None, usage=None) -> None:
        self.n_machines = positive_int("n_machines", n_machines)
        self._shared = self if shared is None else shared._shared
        self.usage = [np.zeros(0, np.int64) for _ in range(self.n_machines)] if usage is None else list(usage)
        if len(self.usage) != self.n_machines:
            raise ValueError(f"usage must hold one counter array per machine ({self.n_machines}), got {len(self.usage)}")
        if shared is None:
            self.ids: dict = {}
            self.tables: dict = {}
            self.slot_of = np.zeros(0, np.int64)  # id -> slot of its table, -1 if none yet
            self.store = np.zeros((0, 1, 1, 5))
            self.plain = np.zeros((0, 1, 5))  # the flutes' sums of each table (what flutes alike read)

    def profile_ids(self, keys) -> np.ndarray:
        """The ids of the profiles ``keys`` (new ones numbered on)."""
        ids = self._shared.ids
        out = np.array([ids.setdefault(key, len(ids)) for key in keys], dtype=np.int64)
        owner = self._shared
        if owner.slot_of.size < len(ids):
            owner.slot_of = np.concatenate([owner.slot_of, np.full(len(ids) - owner.slot_of.size, -1, np.int64)])
        return out

    def add_usage(self, machine: int, ids: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """Add ``samples`` to machine ``machine``'s counts of profiles ``ids``; their totals."""
        counts = self.usage[machine]
        if counts.size < len(self._shared.ids):
            counts = np.concatenate([counts, np.zeros(len(self._shared.ids) - counts.size, np.int64)])
            self.usage[machine] = counts
        counts[ids] += samples  # ids are distinct
        return counts[ids]

    def slots(self, ids, keys, depth_rows, cloud: EdgeCloud, per_tooth: int, step: float) -> np.ndarray:
        """Slots of the tables of profiles ``ids`` (keys ``keys``, depth rows ``depth_rows``),
        building the tables not built before (compiled :func:`_build_tables`)."""
        owner = self._shared
        slots = owner.slot_of[ids]
        missing = np.flatnonzero(slots < 0)
        if missing.size:
            shape = (per_tooth, cloud.flutes, 5)
            if owner.store.shape[1:] != shape:
                if owner.tables:
                    raise ValueError(f"a moment-table store holds {owner.store.shape[1:]} tables, this call needs {shape}")
                owner.store = np.zeros((0,) + shape)
                owner.plain = np.zeros((0, per_tooth, 5))
            used = len(owner.tables)
            if used + missing.size > owner.store.shape[0]:  # grow by doubling
                size = max(2 * owner.store.shape[0], used + missing.size, 8)
                grown, grown_plain = np.zeros((size,) + shape), np.zeros((size, per_tooth, 5))
                grown[:used], grown_plain[:used] = owner.store[:used], owner.plain[:used]
                owner.store, owner.plain = grown, grown_plain
            new = np.arange(used, used + missing.size)
            grid = np.arange(per_tooth) * (2 * np.pi / cloud.flutes / per_tooth)
            _build_tables(np.ascontiguousarray(depth_rows[missing]), 1.0 / step, *_cloud_arrays(cloud), grid,
                          new, owner.store)
            block = owner.store[new]
            plain = block[:, :, 0].copy()
            for f in range(1, cloud.flutes):  # flute 0 + flute 1 + ..., the kernel's order
                plain += block[:, :, f]
            owner.plain[new] = plain
            for i, slot in zip(missing, new):
                owner.tables[keys[i]] = int(slot)
            owner.slot_of[ids[missing]] = new
            slots = owner.slot_of[ids]
        return slots

    @property
    def table_store(self) -> np.ndarray:
        """(profiles, T, F, 5) the tables built so far (shared)."""
        return self._shared.store[: len(self._shared.tables)]


#: Profile indices (distinct depth rows, their keys) kept per profile object: a simulator
#: hands the same profile objects to every pass of a program.
_INDICES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _profile_index(profile: EngagementProfile, cloud: EdgeCloud, per_tooth: int):
    """(rows (N M, bins), first row of each distinct profile (U,), profile of each row
    (N M,), keys (U,)) of ``profile`` -- cached per profile object. Identical depth rows are
    identical profiles, compared byte for byte (exact, batch-independent); a profile
    broadcast over machines (stride 0) is indexed once."""
    key = (cloud.dz, cloud.slices, cloud.flutes, per_tooth)
    cached = _INDICES.get(profile)
    if cached is not None and cached[0] == key:
        return cached[1]
    n, m, bins = profile.depth.shape
    shared = n > 1 and profile.depth.strides[0] == 0
    one = np.ascontiguousarray(profile.depth[0] if shared else profile.depth.reshape(n * m, bins), dtype=float)
    as_bytes = one.view(np.dtype((np.void, one.dtype.itemsize * bins))).ravel()
    _, first_row, profile_id = np.unique(as_bytes, return_index=True, return_inverse=True)
    profile_id = profile_id.ravel()
    keys = [key + (one[r].tobytes(),) for r in first_row]
    if shared:
        rows = np.ascontiguousarray(np.broadcast_to(one, (n, m, bins)).reshape(n * m, bins))
        profile_id = np.tile(profile_id, n)
    else:
        rows = one
    index = (rows, first_row, profile_id, keys)
    try:
        _INDICES[profile] = (key, index)
    except TypeError:  # not weak-referenceable: no cache
        pass
    return index


def _cloud_arrays(cloud: EdgeCloud):
    """The edge points as the kernels read them: offsets mod 2 pi, their sin and cos, the
    heights, each point's flute (points are flute-major)."""
    offset = np.mod(cloud.angle_offset, TWO_PI)
    flute = np.repeat(np.arange(cloud.flutes), cloud.slices).astype(np.int64)
    return offset, np.sin(offset), np.cos(offset), np.ascontiguousarray(cloud.z, dtype=float), flute, cloud.flutes


@inner
def _point_sums(depth, inv_step, offset, sin_o, cos_o, z, flute, f_z, theta, acc):  # pragma: no cover - compiled
    """Each flute's five moments (acc (F, 5): sum 1, sin, cos, sin^2, sin cos of phi) over
    its engaged edge points at spindle angle theta (``engage_points``'s rule, in float64):
    phi = (theta mod 2 pi) + offset (mod 2 pi), engaged when phi < pi, the point's height is
    below the profile's depth at the nearest scan angle, and f_z > 0. sin/cos of phi by the
    angle sum of theta's and the offset's."""
    for f in range(acc.shape[0]):
        for j in range(5):
            acc[f, j] = 0.0
    if not f_z > 0.0:
        return
    bins = depth.size
    two_pi = 2 * np.pi
    reduced = np.mod(theta, two_pi)
    s_t = np.sin(reduced)
    c_t = np.cos(reduced)
    for p in range(offset.size):
        phi = reduced + offset[p]
        if phi >= two_pi:
            phi -= two_pi
        if not phi < np.pi:
            continue
        b = min(np.int64(phi * inv_step + 0.5), bins - 1)
        if not z[p] < depth[b]:
            continue
        s = s_t * cos_o[p] + c_t * sin_o[p]  # sin(theta + offset)
        c = c_t * cos_o[p] - s_t * sin_o[p]  # cos(theta + offset)
        f = flute[p]
        acc[f, 0] += 1.0
        acc[f, 1] += s
        acc[f, 2] += c
        acc[f, 3] += s * s
        acc[f, 4] += s * c


@kernel
def _build_tables(depth_rows, inv_step, offset, sin_o, cos_o, z, flute, n_flutes, grid, slots,
                  store):  # pragma: no cover - compiled
    """store[slots[u], c] = each flute's moments of profile u at spindle angle grid[c]
    (f_z = 1: the moments do not depend on the feed)."""
    acc = np.empty((n_flutes, 5))
    for u in range(depth_rows.shape[0]):
        for c in range(grid.size):
            _point_sums(depth_rows[u], inv_step, offset, sin_o, cos_o, z, flute, 1.0, grid[c], acc)
            store[slots[u], c] = acc


def runout_chip_load(offset, phase, flutes: int) -> np.ndarray:
    """Chip-load change of each flute from radial runout (Kline & DeVor 1983), (N, F) [m].

    The tool axis is offset by ``offset`` e [m] (>= 0) from the spindle axis, towards the
    angle ``phase`` lambda [rad] counted from flute 0 in the direction of rotation, so flute j
    (at 2 pi j / F from flute 0, see :func:`edge_cloud`) cuts at the radius
    r_j = R + e cos(lambda - 2 pi j / F) (Altintas 2012, sec. 2.4). Flute j removes what the
    flute before it left, and with immersion phi = theta + 2 pi j / F the flute that passed
    flute j's angle one tooth period earlier is flute j + 1: in Kline and DeVor's
    h_j = (f_z + r_j - r_(j-1)) sin(phi), with flutes numbered in the order in which they pass
    a point, "j - 1" is here j + 1 (mod F), and dc_j = r_j - r_(j+1). ``offset`` and
    ``phase`` broadcast to (N,); sum_j dc_j = 0 (the mean chip load is unchanged).
    """
    flutes = positive_int("flutes", flutes)
    e = np.atleast_1d(np.asarray(offset, dtype=float))
    lam = np.atleast_1d(np.asarray(phase, dtype=float))
    if e.ndim != 1 or not np.all(np.isfinite(e)) or np.any(e < 0):
        raise ValueError(f"offset must be finite and non-negative (N,) [m], got {offset!r}")
    if lam.ndim != 1 or not np.all(np.isfinite(lam)):
        raise ValueError(f"phase must be finite (N,) [rad], got {phase!r}")
    e, lam = np.broadcast_arrays(e, lam)
    angle = TWO_PI * np.arange(flutes) / flutes
    r = e[:, None] * np.cos(lam[:, None] - angle)
    return r - np.roll(r, -1, axis=1)  # r_j - r_(j+1), flute F = flute 0


def _flute_weights(name: str, value, n: int, flutes: int, nonnegative: bool):
    """(N, F) float weights, or None when absent; ValueError naming ``name`` otherwise."""
    if value is None:
        return None
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an (N, F) array of real numbers [m], got {value!r}") from None
    if arr.ndim == 1:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != flutes or arr.shape[0] not in (1, n):
        raise ValueError(f"{name} must have shape (N={n}, F={flutes}) or (F={flutes},), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if nonnegative and np.any(arr < 0):
        raise ValueError(f"{name} must be non-negative (extra flank wear per flute [m]), got {arr.tolist()}")
    return np.broadcast_to(arr, (n, flutes))
