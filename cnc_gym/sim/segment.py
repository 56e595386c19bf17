"""The per-segment physics of a pass, a mixin of ``MachiningSimulator``: the segment plans and
each segment's engagement (``contact.engagement_lookup``), forces and cutting torque
(``cutting.lookup_forces``), the spindle drive's load, the sensed channels and the material
removal (``cut_line`` / ``cut_arc``). The simulator's module docstring documents the model.
"""

from __future__ import annotations

import numpy as np

from cnc_gym.machine.noise import seed_from
from cnc_gym.machine.sensors import (
    measure_machines,
)
from cnc_gym.process.contact import (
    EngagementProfile,
    MomentTables,
    ZMap,
    cut_arc,
    cut_line,
    engagement_lookup,
    engagement_profile,
)
from cnc_gym.process.cutting import EdgeCoefficients, lookup_forces, thesis_beta
from cnc_gym.process.materials import MM, Material
from cnc_gym.process.trajectory import CircularPath, LinearPath
from cnc_gym.sim.config import MACHINES_PER_CHUNK
from cnc_gym.sim.machine_state import MachineState
from cnc_gym.sim.pass_plan import PartState, SegmentPlan, segment_plans, spread


class SegmentPhysics:
    """What ``MachiningSimulator._run_pass`` computes per part and segment (the attributes it reads
    are the simulator's: ``config``, ``geometry``, ``machine``, ``motor``, ``programs``, ...)."""


    def _plans(self, job: int, k_pass: int, samples, toolpath, resolution: float) -> list[SegmentPlan]:
        """The segments of pass ``k_pass`` of job ``job`` (``pass_plan.segment_plans``, computed once)."""
        key = (job, k_pass)
        if key not in self._segment_plans:
            self._segment_plans[key] = segment_plans(samples, toolpath, self.geometry.flutes,
                                                     self.programs[job].spindle_speed, resolution)
        return self._segment_plans[key]


    def _base_positions(self, job: int, k_pass: int, samples) -> np.ndarray:
        """(S, 3) the tool tip of pass ``k_pass`` of job ``job`` in the machine base frame
        (the workpiece pose, eq. 3.12), computed once."""
        key = ("base", job, k_pass)
        if key not in self._segment_plans:
            base = samples.position @ self.stock.pose[:3, :3].T + self.stock.pose[:3, 3]
            base.flags.writeable = False  # shared by every pass's result
            self._segment_plans[key] = base
        return self._segment_plans[key]


    def _part_state(self, job: int, k_pass: int, plan: "SegmentPlan", heights: np.ndarray) -> "PartState":
        """The engagement profile of segment ``plan`` on the part ``heights`` (one machine)
        and the part after the segment's cut, kept for the next parts (every part of a
        program is cut the same way; the cache is used only for machines whose part equals
        ``heights`` exactly)."""
        s = self.stock
        one = ZMap(heights[None].copy(), s.x0, s.y0, s.resolution, s.floor, s.pose, s.setup)
        profile = engagement_profile(one, self.geometry, plan.centre[:, :2], plan.centre[:, 2], plan.direction)
        removed = self._remove(one, plan.segment)
        state = PartState(heights.copy(), profile, one.heights[0].copy(), float(removed[0]))
        self._parts[(job, k_pass, plan.index)] = state
        return state


    def _segment(self, st, zmap, tables, samples, plan, omega, theta0, clock, fields, contact, job, shared_part, edges):
        """Contact, forces and wear of one toolpath segment (``plan``) of job ``job``;
        ``shared_part``: the segment on one part that every machine has (its ``PartState``;
        default: the profile is scanned from each machine's part)."""
        cfg, geo = self.config, self.geometry
        profile = None if shared_part is None else shared_part.profile_for(st.n)
        cols, position, counts, mid, f_z = plan.cols, plan.position, plan.counts, plan.mid, plan.feed_per_tooth
        n = st.n
        if plan.cut:
            if profile is None:
                profile = engagement_profile(zmap, geo, plan.centre[:, :2], plan.centre[:, 2], plan.direction)
            in_contact = profile.contact  # (N, M)
            depth = profile.axial_depth
            if not plan.segment.spindle and in_contact.any():  # a G-code feed move after M5
                raise ValueError(f"line {plan.segment.line}: a feed move with the spindle off (M5, or no M3/M4 with "
                                 f"S > 0) reaches the stock: the simulator cuts with the spindle on only")
        else:  # rapid moves are traverses in air by construction of the program
            in_contact = np.zeros((n, mid.size), dtype=bool)
            depth = np.zeros((n, mid.size))
        dt = 1.0 / cfg.sample_rate
        # wear along the segment: the clock advances by R(v, f_z, a_p) dt at every position in contact
        v_c = omega * geo.radius
        vb_pos = np.empty((n, mid.size))
        clock_pos = np.empty((n, mid.size))
        for k, law in enumerate(st.wear_laws):
            a_p = np.maximum(depth[k], 1e-6)
            rate = law.clock_rate(v_c, np.maximum(f_z[mid], 1e-9), a_p, st.rate_multiplier[k])
            step = np.where(in_contact[k], rate * counts * dt, 0.0)
            clock_pos[k] = clock[k] + np.concatenate([[0.0], np.cumsum(step)[:-1]])
            vb_pos[k] = law.vb_at_clock(clock_pos[k])
            clock[k] = clock[k] + np.cumsum(step)[-1]  # the same rounding as clock_pos
        spread(position, cols, (vb_pos, clock_pos, np.ascontiguousarray(depth, dtype=float), np.ascontiguousarray(in_contact)),
               (fields["vb"], fields["clock"], fields["depth"], contact))
        if not plan.cut or not in_contact.any():
            return clock
        theta = theta0[:, None] + omega * samples.t[cols][None, :]
        if cfg.load_model == "physical":
            flutes, coefficients = edges  # the pass's (``_edges``)
            # machines in chunks: the (moments, terms, forces) temporaries of a chunk stay small
            # enough for the allocator to reuse them (fresh pages of a whole batch's arrays cost
            # ~10x the kernels' work in page faults)
            for r0 in range(0, n, MACHINES_PER_CHUNK):
                rows = slice(r0, min(r0 + MACHINES_PER_CHUNK, n))
                size = rows.stop - rows.start
                if size == n:
                    part = profile
                elif shared_part is not None:
                    part = shared_part.profile_for(size)
                else:
                    part = EngagementProfile(profile.angles, profile.depth[rows], tuple(f[rows] for f in profile.feed_frame),
                                             profile.entry[rows], profile.exit[rows], profile.axial_depth[rows],
                                             profile.contact[rows])
                chunk_tables = MomentTables(size, shared=tables, usage=tables.usage[rows])
                lookup = engagement_lookup(part, self._clouds[job], np.broadcast_to(f_z, (size, f_z.size)), theta[rows],
                                           np.broadcast_to(position, (size, position.size)), cache=chunk_tables,
                                           **{key: value[rows] for key, value in flutes.items()})
                tables.usage[rows] = chunk_tables.usage
                # the moments and the edge forces in one compiled pass, into the pass's fields
                lookup_forces(lookup, coefficients[rows], fields["vb"][rows, cols], geo.radius,
                              tuple(fields[name] for name in ("load", "tangential", "normal", "fx", "fy")), rows, cols)
        else:
            self._thesis_load(st, np.arange(cols.start, cols.stop), fields, contact, omega)
        return clock


    def _thesis_load(self, st, cols, fields, contact, omega) -> None:
        """The thesis's beta model (eq. 5.42-5.46): load = f r F_n,wear, A = a dh."""
        geo, cfg = self.geometry, self.config
        for k, material in enumerate(st.materials):
            dh_mm = fields["depth"][k, cols] / MM
            rake = st.tools[k].rake_angle
            shear = np.pi / 4 - 0.5 * (np.arctan(material.sliding_friction) - rake)  # eq. 5.24
            res = thesis_beta(material, chip_area_mm2=cfg.thesis_feed / MM * dh_mm, spindle_speed=omega,
                              radius_mm=geo.radius / MM, shear_angle=shear, rake_angle=rake,
                              time=st.cut_time[k] + np.cumsum(contact[k, cols]) / cfg.sample_rate,
                              cutting_speed=omega * geo.radius)
            on = contact[k, cols]
            fields["tangential"][k, cols] = np.where(on, res.tangential_force, 0.0)
            fields["normal"][k, cols] = np.where(on, res.normal_force, 0.0)
            fields["load"][k, cols] = np.where(on, material.sliding_friction * geo.radius * res.normal_force, 0.0)


    # ------------------------------------------------------------------ shop-floor nuisances
    def _next_blank(self, st: MachineState, rngs) -> None:
        """The effects' per-part draws before the pass (e.g. ``effects.material``'s blank),
        from each machine's Generator."""
        for effect, spec in self._effects:
            if spec.enabled:
                effect.before_pass(spec, st, rngs)


    def _coefficients_of(self, st: MachineState) -> EdgeCoefficients:
        """Linear-edge coefficients per machine (N, 1): the material's, x the effects'
        factors (``Effect.coefficient_factors``: the tool's edge factors, the blank's
        strength), a coefficient's factors multiplied together before they scale it."""
        stacked = EdgeCoefficients.per_machine([self._edge_coefficients(m) for m in st.materials])
        factors: dict = {}
        for effect, spec in self._effects:
            for name, factor in (effect.coefficient_factors(spec, st) or {}).items():
                factors[name] = factor if name not in factors else factors[name] * factor
        for name, factor in factors.items():
            object.__setattr__(stacked, name, getattr(stacked, name) * factor)
        return stacked


    def _edges(self, st: MachineState) -> tuple[dict, np.ndarray]:
        """(flute terms, coefficient table (N, 7)) of the machines' tools on their blanks."""
        return self._flute_terms(st), self._coefficients_of(st).table(st.n)


    def _flute_terms(self, st: MachineState) -> dict:
        """Per-flute chip-load change (the effects' ``Effect.flute_chip``, e.g. runout) and
        extra wear (``state.flute_wear``, e.g. chipping) for ``contact.engagement_moments``;
        none when every flute is alike."""
        flutes = self.geometry.flutes
        chip = None
        for effect, spec in self._effects:
            part = effect.flute_chip(spec, st, flutes)
            if part is not None:
                chip = part if chip is None else chip + part
        if chip is None and not np.any(st.flute_wear != 0.0):
            return {}
        return {"flute_chip": np.zeros((st.n, flutes)) if chip is None else chip, "flute_wear": st.flute_wear.copy()}


    def _drive_load(self, st: MachineState, load: np.ndarray, omega: float) -> np.ndarray:
        """The load as the drive's nominal loop sees it (the effects' ``Effect.drive_load``,
        e.g. the spindle's thermal state)."""
        for effect, spec in self._effects:
            if spec.enabled:
                load = effect.drive_load(spec, st, load, omega, self.motor)
        return load


    def _sense(self, st: MachineState, true: np.ndarray, time: np.ndarray, rngs) -> np.ndarray:
        """(C, N, S) sensed signals: every machine's own chain (``st.sensors``), its draws
        from one seed of its own Generator, all machines in one compiled pass
        (``sensors.measure_machines``); ``st.sensor_walk`` carried over."""
        channels = self.config.channels
        for k, chain in enumerate(st.sensors):
            if chain.channels != channels:
                raise ValueError(f"machine {k}'s sensor chain measures {chain.channels}, the simulator {channels}")
        seeds = np.array([seed_from(g) for g in rngs], dtype=np.uint64)
        sensed, st.sensor_walk[:] = measure_machines(list(st.sensors), true, time, seeds, walk=st.sensor_walk)
        return sensed


    def _edge_coefficients(self, material: Material) -> EdgeCoefficients:
        """Linear-edge coefficients of a work material (kept per material object)."""
        if material not in self._coefficients:
            self._coefficients[material] = EdgeCoefficients.for_material(material)
        return self._coefficients[material]


    def _remove(self, zmap, seg) -> np.ndarray:
        path = seg.trajectory.path
        if isinstance(path, LinearPath):
            return cut_line(zmap, self.geometry, path.p_start[:2], path.p_end[:2], path.p_start[2], path.p_end[2])
        if isinstance(path, CircularPath):
            start = np.arctan2(*(path.p_start[:2] - path.center[:2])[::-1])
            sweep = path.sweep * np.sign(path.axis[2])
            return cut_arc(zmap, self.geometry, path.center[:2], path.radius, start, sweep, path.p_start[2])
        raise ValueError(f"cannot remove material along a {type(path).__name__}")
