"""Run the simulator on the numpy oracle of every compiled stage (a context manager).

Inside ``numpy_oracle()`` the engagement moments, edge forces, spindle loop, sensor chain and
pass features are cnc-gym 0.1's numpy implementations (this folder); the bookkeeping around
them (segment plans, the parts' cache, the env) is the package's own, so a comparison
isolates the compiled kernels.
"""

from __future__ import annotations

import collections
import contextlib

from oracle import contact as oracle_contact
from oracle import cutting as oracle_cutting
from oracle import features as oracle_features
from oracle import sensors as oracle_sensors
from oracle.spindle import OracleDrive

import cnc_gym.envs.bounds as bounds_module
import cnc_gym.envs.core as env_module
import cnc_gym.sim.segment as segment_module
from cnc_gym.machine.sensors import SensorModel
from cnc_gym.machine.spindle import SpindleDrive


class _OracleTables:
    """The 0.1 dict of tables and per-machine usage dicts behind a simulator's tables: one
    per shared store; a machine whose counters were reset (a new tool) starts afresh."""

    def __init__(self):
        self.states = {}

    def cache_for(self, cache):
        shared = cache._shared
        state = self.states.setdefault(id(shared), {"usage": {}, "alive": [shared]})
        old = oracle_contact.MomentTables(cache.n_machines)
        for k, counts in enumerate(cache.usage):
            # a machine's counter array (never grown here: the compiled add_usage is not
            # called) stands for its tool; a new tool brings a new array
            if id(counts) not in state["usage"]:
                state["usage"][id(counts)] = {}
                state["alive"].append(counts)  # keeps the id from being reused
            old.usage[k] = state["usage"][id(counts)]
        return old, state

    def engagement_moments(self, profile, cloud, feed_per_tooth, spindle_angle, position, cache=None, **flutes):
        chunk = 8192  # 0.1's chunk of samples per edge-point call
        if cache is None:
            return oracle_contact.engagement_moments(profile, cloud, feed_per_tooth, spindle_angle, position,
                                                     chunk=chunk, **flutes)
        old, state = self.cache_for(cache)
        # the compiled path keys its tables by the cloud's slicing too (0.1 keyed them by the
        # depth row only, so jobs with different clouds could share one): key the oracle alike
        prefix = repr((cloud.dz, cloud.slices)).encode()
        tables = state.setdefault(prefix, {})
        old.tables = tables
        return oracle_contact.engagement_moments(profile, cloud, feed_per_tooth, spindle_angle, position, chunk=chunk,
                                                 cache=old, **flutes)


class _DeferredLookup:
    """What the simulator's ``engagement_lookup`` was called with, for the oracle's
    ``lookup_forces`` to evaluate with 0.1's moments and forces."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _oracle_lookup_forces(tables, calls):
    """``cutting.lookup_forces`` on the oracle: 0.1's engagement moments of the deferred
    lookup, then 0.1's edge forces, written into the simulator's fields."""
    import numpy as np

    from cnc_gym.process.cutting import EdgeCoefficients

    def lookup_forces(lookup, coefficients, vb, radius, outputs, rows, cols):
        calls["engagement"] += 1
        eng = tables.engagement_moments(*lookup.args, **lookup.kwargs)
        calls["forces"] += 1
        forces = oracle_cutting.mechanistic_forces(eng, EdgeCoefficients.from_table(np.asarray(coefficients)), vb, radius)
        for out, value in zip(outputs, (forces.torque, forces.tangential, forces.radial, forces.fx, forces.fy)):
            out[rows, cols] = value

    return lookup_forces


def _counted(calls, name, func):
    """``func`` that counts its calls in ``calls[name]`` (a plain function: bound as a
    method where it replaces one)."""

    def counted(*args, **kwargs):
        calls[name] += 1
        return func(*args, **kwargs)

    return counted


@contextlib.contextmanager
def numpy_oracle():
    """Every compiled stage replaced by its numpy oracle while the block runs. Yields a
    ``Counter`` of the oracle stages' calls ("engagement", "forces", "spindle", "sensors",
    "features"), so that a test can prove the oracle ran: a call moved out of the patched
    module would leave its stage at zero instead of silently comparing the kernel with itself."""
    tables = _OracleTables()
    drives = {}
    calls = collections.Counter()

    def loop(self, reference, disturbance, mode, x0):
        import numpy as np

        outputs, final = drives.setdefault(id(self), (self, OracleDrive(self)))[1]._linear(
            np.stack([reference, disturbance], axis=-1), mode, x0)
        return tuple(np.moveaxis(outputs, -1, 0)), final

    def stepwise(self, inputs, mode, x0):
        return drives.setdefault(id(self), (self, OracleDrive(self)))[1]._stepwise(inputs, mode, x0)

    def sense(self, st, true, time, rngs):
        import numpy as np

        sensed = np.empty_like(true)
        for k, chain in enumerate(st.sensors):  # each machine's chain on its own Generator
            sensed[:, k : k + 1], st.sensor_walk[k : k + 1] = oracle_sensors.measure(
                chain, true[:, k : k + 1], time[k : k + 1], rngs[k], walk=st.sensor_walk[k : k + 1])
        return sensed

    saved = [(segment_module, "engagement_lookup"), (segment_module, "lookup_forces"),
             (SpindleDrive, "_loop"), (SpindleDrive, "_stepwise"), (SensorModel, "measure"),
             (segment_module.SegmentPhysics, "_sense"), (env_module, "pass_features"),
             (bounds_module, "pass_features")]
    originals = [getattr(owner, name) for owner, name in saved]
    segment_module.engagement_lookup = _DeferredLookup
    segment_module.lookup_forces = _oracle_lookup_forces(tables, calls)
    SpindleDrive._loop = _counted(calls, "spindle", loop)
    SpindleDrive._stepwise = _counted(calls, "spindle", stepwise)
    SensorModel.measure = _counted(calls, "sensors", oracle_sensors.measure)
    segment_module.SegmentPhysics._sense = _counted(calls, "sensors", sense)
    env_module.pass_features = _counted(calls, "features", oracle_features.pass_features)
    bounds_module.pass_features = _counted(calls, "features", oracle_features.pass_features)
    try:
        yield calls
    finally:
        for (owner, name), value in zip(saved, originals):
            setattr(owner, name, value)
