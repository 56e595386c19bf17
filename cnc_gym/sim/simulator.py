"""The machining simulator: a program of passes through contact, forces, wear and spindle.

For N independent machines at once (batch axis first; one machine is N = 1), each pass:

1. the pass's toolpath (workpiece frame, tool-tip positions) is sampled at ``sample_rate``;
2. per toolpath segment, the engagement profile is scanned once per grid cell of travel from
   the Z-map as it was before the segment (``contact.engagement_profile``), the rotating edge
   points of every sample are evaluated against it (``contact.engage_points``) and summed into
   forces and the cutting torque (``cutting.lookup_forces``: the lookup and the edge forces of
   ``cutting.mechanistic_forces`` in one compiled pass; or the thesis's beta model);
3. flank wear advances along the segment through the wear clock (``wear.WearLaw``), so VB --
   and with it the rubbing forces -- grow within the pass and carry over to the next;
4. the material swept by the segment is removed (``contact.cut_line`` / ``cut_arc``);
5. the spindle drive holds the commanded speed against the load (``spindle.SpindleDrive``),
   giving the motor torque, speed and current, which the sensor model turns into the signals
   a machine offers (noise, quantisation, bias, drift; seeded by the caller's Generator).

The load is computed along the commanded kinematics (spindle angle omega_ref t, nominal feed
per tooth): the regulated speed deviates by well under 0.5 %, and the drive's response is
then exact for that load (one-way coupling, see docs/model.md).

This module is the orchestration of a pass; its parts live beside it, one job a file:
``machines`` (machine presets, the feed drive), ``program`` (``MachiningProgram``, the pass
size limits), ``machine_state`` (``MachineState``, one row per machine), ``pass_plan`` (the
segments' plan and the part cache), ``results`` (``PassResult``, ``PartGroup``,
``RunResult``) and ``pool`` (``MachinePool``: simulators in parallel threads). Their names
are still importable from here.
"""

from __future__ import annotations

from dataclasses import fields as dataclass_fields
from typing import Sequence

import numpy as np

from cnc_gym._util.validation import positive_int
from cnc_gym.effects.realism import Realism, ToolDraws
from cnc_gym.machine.presets import MACHINES, FeedDrive, Machine, get_machine  # noqa: F401 (re-exported)
from cnc_gym.machine.sensors import (  # noqa: F401 (re-exported)
    CHANNELS,
    DEFAULT_CHANNELS,
    NOISELESS,
    PassSignals,
    SensorModel,
    check_channels,
)
from cnc_gym.machine.spindle import SpindleDrive, SpindleMotor
from cnc_gym.process.contact import MomentTables, ZMap, edge_cloud
from cnc_gym.process.cutting import physical_beta
from cnc_gym.process.materials import Material, Tool
from cnc_gym.process.trajectory import CUT
from cnc_gym.process.wear import WearLaw
from cnc_gym.sim.config import (  # noqa: F401
    LOAD_MODELS,
    MACHINES_PER_CHUNK,
    SPEED_CHANGE_TOLERANCE,
    SPEED_HEADROOM,
    SimulationConfig,
)
from cnc_gym.sim.machine_state import MachineState, as_list, objects
from cnc_gym.sim.program import (  # noqa: F401
    MAX_BATCH_SAMPLES,
    MAX_PASS_SAMPLES,
    MachiningProgram,
    check_pass_size,
)
from cnc_gym.sim.results import PartGroup, PassResult, RunResult
from cnc_gym.sim.segment import SegmentPhysics


class MachiningSimulator(SegmentPhysics):
    """N machines running the same program, each with its own tool instance, material,
    wear law, wear-rate multiplier, initial wear and sensor noise (``state``, a
    :class:`MachineState`).

    Parameters
    ----------
    program : MachiningProgram
    stock : ZMap with one machine: the part as loaded (copied for every machine and part)
    tools, materials, wear_laws : one, or N (tools must share their geometry)
    machine : a Machine (or just its SpindleMotor); the drive and its two controllers are
        designed for its motor, its workpiece chain poses the stock
    n_machines : N
    config : SimulationConfig
    sensors : SensorModel (or N of them)
    rate_multiplier : (N,) tool-to-tool wear-rate factors
    initial_vb : (N,) flank wear of the new tools [m]
    realism : ``realism.Realism`` (default: every effect off) -- the per-part, per-pass
        nuisances the simulator draws from each machine's Generator
    tool_draws : the new tools' ``realism.ToolDraws`` (one, or N; default neutral)
    """

    def __init__(
        self,
        program: MachiningProgram | Sequence[MachiningProgram],
        stock: ZMap,
        tools: Tool | Sequence[Tool],
        materials: Material | Sequence[Material],
        wear_laws: WearLaw | Sequence[WearLaw],
        machine: Machine | SpindleMotor,
        n_machines: int = 1,
        config: SimulationConfig = SimulationConfig(),
        sensors: SensorModel | Sequence[SensorModel] | None = None,
        rate_multiplier=1.0,
        initial_vb=0.0,
        realism: Realism | None = None,
        tool_draws: ToolDraws | Sequence[ToolDraws] | None = None,
        job_weights=None,
        jobs=0,
    ) -> None:
        n = positive_int("n_machines", n_machines)
        if stock.n_machines != 1:
            raise ValueError(f"stock must hold one machine's part, got {stock.n_machines}")
        if isinstance(machine, SpindleMotor):
            machine = Machine(machine.name, machine)
        if not isinstance(machine, Machine):
            raise ValueError(f"machine must be a Machine or a SpindleMotor, got {type(machine).__name__}")
        motor = machine.motor
        self.machine = machine
        programs = tuple(program) if isinstance(program, (tuple, list)) else (program,)
        if not programs or not all(isinstance(p, MachiningProgram) for p in programs):
            raise ValueError(f"program must be a MachiningProgram or a sequence of them (a job mix), got {program!r}")
        if len(programs) > 1 and any(len(p.passes) != 1 for p in programs):
            raise ValueError("the programs of a job mix must be one-pass programs (one part per pass)")
        self.programs = programs
        self.program, self.config, self.motor = programs[0], config, motor
        weights = np.ones(len(programs)) if job_weights is None else np.asarray(job_weights, dtype=float)
        if weights.shape != (len(programs),) or not np.all(np.isfinite(weights)) or np.any(weights < 0) or weights.sum() <= 0:
            raise ValueError(f"job_weights must be {len(programs)} non-negative numbers with a positive sum, got {job_weights!r}")
        self.job_weights = weights / weights.sum()
        check_pass_size(programs, config.sample_rate, n)
        # the back-EMF at the commanded speed must leave voltage for R i and L di/dt
        for prog in programs:
            if prog.spindle_speed > SPEED_HEADROOM * motor.no_load_speed:
                raise ValueError(
                    f"spindle_speed={prog.spindle_speed} rad/s exceeds {SPEED_HEADROOM:.0%} of the {motor.name!r} "
                    f"motor's no-load speed {motor.no_load_speed:.0f} rad/s"
                )
        # the machine poses the program's frame; the part keeps its own setup within it (3+2)
        self.stock = ZMap(stock.heights.copy(), stock.x0, stock.y0, stock.resolution, stock.floor, machine.workpiece_pose,
                          stock.setup)
        tools = as_list("tools", tools, n, Tool)
        if len({t.geometry for t in tools}) != 1:
            raise ValueError("tools must share one geometry (diameter, flutes, flute length, helix)")
        self.geometry = tools[0].geometry
        materials = as_list("materials", materials, n, Material)
        wear_laws = as_list("wear_laws", wear_laws, n, WearLaw)
        if sensors is None:
            sensors = SensorModel.for_channels(config.channels)
        sensors = as_list("sensors", sensors, n, SensorModel)
        mult = np.broadcast_to(np.asarray(rate_multiplier, dtype=float), (n,)).copy()
        vb0 = np.broadcast_to(np.asarray(initial_vb, dtype=float), (n,)).copy()
        for name, arr in (("rate_multiplier", mult), ("initial_vb", vb0)):
            if not np.all(np.isfinite(arr)) or np.any(arr < 0) or (name == "rate_multiplier" and np.any(arr <= 0)):
                raise ValueError(f"{name} must be finite and positive, got {arr}")
        self.realism = Realism.off() if realism is None else realism
        if not isinstance(self.realism, Realism):
            raise ValueError(f"realism must be a Realism, got {realism!r}")
        #: (effect, parameters) of the realism's effects (cnc_gym.effects), on or off
        self._effects = self.realism.active()
        zeros = np.zeros(n)
        flutes, n_channels = self.geometry.flutes, len(config.channels)
        self.state = MachineState(
            vb=vb0, vb_initial=vb0.copy(), vb_limit=np.array([t.vb_limit for t in tools]), rate_multiplier=mult,
            time=zeros.copy(), cut_time=zeros.copy(), theta=zeros.copy(), spindle_state=np.zeros((n, 5)),
            heights=np.repeat(self.stock.heights, n, axis=0), tools=objects(tools), materials=objects(materials),
            wear_laws=objects(wear_laws), sensors=objects(sensors), usage=objects([np.zeros(0, np.int64) for _ in range(n)]),
            flute_wear=np.zeros((n, flutes)), sensor_walk=np.zeros((n, n_channels)), job=self._jobs_of("jobs", jobs, n),
            effects=self._effect_state(n, flutes, config.channels),
        )
        self._set_draws(np.arange(n), tool_draws)
        self._tables = MomentTables(1)  # moment tables of recurring profiles, shared by all machines (contact)
        self._samples: dict = {}  # the sampled toolpath of each (job, pass) of the programs
        self._segment_plans: dict = {}  # what each segment of each (job, pass) needs of the program
        self._parts: dict = {}  # (job, pass, segment) -> PartState: profiles and cuts of the parts
        self._coefficients: dict = {}  # linear-edge coefficients of each material seen
        # one edge cloud per program, sliced over its own deepest cut: slices are counted
        # whole (contact.engage_points), so a cloud sized for another job's depth would engage
        # a whole number of its slices, not this job's a_p
        self._clouds = tuple(edge_cloud(self.geometry, min(max(self._max_depth(p), self.stock.resolution),
                                                           self.geometry.flute_length), slices=config.axial_slices)
                             for p in programs)
        # one drive tuning per job's spindle speed (the contact controller is tuned for the
        # nominal load at that speed): a CNC switches its speed-loop parameter set per program
        self.drives = tuple(SpindleDrive.design(motor, config.sample_rate, contact_damping=self._nominal_damping(p))
                            for p in programs)
        self.drive = self.drives[0]
        self.reset()

    def _effect_state(self, n: int, flutes: int, channels) -> dict:
        """The realism's effects' per-machine state (``Effect.state``); a name may be used once."""
        out: dict = {}
        core = {f.name for f in dataclass_fields(MachineState)}
        for effect, _ in self._effects:
            for name, value in effect.state(n, flutes, channels).items():
                if name in out or name in core:
                    raise ValueError(f"effect {effect.name!r} declares state {name!r}, already a state of the machine "
                                     "or of another effect")
                if np.shape(value)[:1] != (n,):
                    raise ValueError(f"effect {effect.name!r}'s state {name!r} must have {n} rows, got {np.shape(value)}")
                out[name] = value
        return out

    # ------------------------------------------------------------------ views of the state
    @property
    def n(self) -> int:
        return self.state.n

    vb = property(lambda self: self.state.vb, doc="(N,) flank wear VB of the wear law (all flutes) [m]")
    vb_max = property(lambda self: self.state.vb_max, doc="(N,) the tools' VB: the most worn flute's [m]")
    vb_limit = property(lambda self: self.state.vb_limit, doc="(N,) the tools' VB_lim [m]")
    cut_time = property(lambda self: self.state.cut_time, doc="(N,) engaged cutting time of the tools [s]")
    time = property(lambda self: self.state.time, doc="(N,) machine time of the tools [s]")
    materials = property(lambda self: list(self.state.materials), doc="the machines' work materials")
    wear_laws = property(lambda self: list(self.state.wear_laws), doc="the machines' wear laws")
    sensors = property(lambda self: list(self.state.sensors), doc="the machines' sensor chains")

    def state_row(self, row: int, part: bool = True) -> MachineState:
        """A copy of machine ``row``'s state (one row; ``part=False``: without its Z-map)."""
        return self.state.take([row], part=part)

    @property
    def zmap(self) -> ZMap:
        """The parts on the machines (a view of ``state.heights``)."""
        s = self.stock
        return ZMap(self.state.heights, s.x0, s.y0, s.resolution, s.floor, s.pose, s.setup)

    # ------------------------------------------------------------------ state
    def reset_machines(self, rows, *, initial_vb=0.0, rate_multiplier=1.0, materials=None, wear_laws=None,
                       sensors=None, tool_draws=None, jobs=None) -> None:
        """New tools on machines ``rows`` (the others go on): wear, time and spindle restart.

        Only for one-pass programs (a part per pass), where every machine is at the same
        point of the program whatever its history.
        """
        if len(self.program.passes) != 1:
            raise ValueError("reset_machines needs one-pass programs (one part per pass)")
        rows = np.atleast_1d(np.asarray(rows, dtype=int))
        if np.any(rows < 0) or np.any(rows >= self.n):
            raise ValueError(f"rows must lie in [0, {self.n}), got {rows.tolist()}")
        vb0 = np.broadcast_to(np.asarray(initial_vb, dtype=float), rows.shape)
        mult = np.broadcast_to(np.asarray(rate_multiplier, dtype=float), rows.shape)
        if not (np.all(np.isfinite(vb0)) and np.all(vb0 >= 0)):
            raise ValueError(f"initial_vb must be finite and non-negative, got {vb0}")
        if not (np.all(np.isfinite(mult)) and np.all(mult > 0)):
            raise ValueError(f"rate_multiplier must be finite and positive, got {mult}")
        st = self.state
        st.vb[rows] = vb0
        st.vb_initial[rows] = vb0
        st.rate_multiplier[rows] = mult
        for name, values, kind in (("materials", materials, Material), ("wear_laws", wear_laws, WearLaw),
                                   ("sensors", sensors, SensorModel)):
            if values is not None:
                getattr(st, name)[rows] = objects(as_list(name, list(values), rows.size, kind))
        st.usage[rows] = objects([np.zeros(0, np.int64) for _ in rows])
        self._set_draws(rows, tool_draws)
        st.time[rows] = 0.0
        st.cut_time[rows] = 0.0
        st.theta[rows] = 0.0
        if jobs is not None:
            st.job[rows] = self._jobs_of("jobs", jobs, rows.size)
        st.spindle_state[rows] = self._equilibrium(st.job[rows])

    def _set_draws(self, rows, tool_draws) -> None:
        """New tools' nuisance state on ``rows``: their draws, a cold spindle, no chips, a
        new batch of blanks at the next part, zero sensor walk."""
        st = self.state
        draws = [ToolDraws()] * len(rows) if tool_draws is None else as_list("tool_draws", tool_draws, len(rows), ToolDraws)
        st.flute_wear[rows] = 0.0
        st.sensor_walk[rows] = 0.0
        for effect, _ in self._effects:
            effect.new_tools(st, rows, [d.of(effect) for d in draws])

    def reset(self, initial_vb=None) -> None:
        """New tools (wear ``initial_vb``), a fresh part, the spindle at speed."""
        st = self.state
        if initial_vb is not None:
            st.vb[:] = np.broadcast_to(np.asarray(initial_vb, dtype=float), (self.n,))
        st.vb_initial[:] = st.vb
        st.time[:] = 0.0
        st.cut_time[:] = 0.0
        st.theta[:] = 0.0
        st.heights[:] = self.stock.heights
        st.usage[:] = objects([np.zeros(0, np.int64) for _ in range(self.n)])
        st.spindle_state[:] = self._equilibrium(st.job)
        st.flute_wear[:] = 0.0
        st.sensor_walk[:] = 0.0
        every = np.arange(self.n)
        for effect, _ in self._effects:
            effect.restart(st, every)
        self.pass_index = 0
        self._tables = MomentTables(1)

    def _jobs_of(self, name: str, jobs, n: int) -> np.ndarray:
        """(n,) job indices, validated against the job mix."""
        out = np.broadcast_to(np.asarray(jobs), (n,))
        if out.dtype.kind not in "iu" or np.any(out < 0) or np.any(out >= len(self.programs)):
            raise ValueError(f"{name} must be job indices in [0, {len(self.programs)}), got {jobs!r}")
        return out.astype(np.int64).copy()

    def _equilibrium(self, jobs) -> np.ndarray:
        """(n, 5) drive states at speed, no load, for machines on ``jobs``."""
        jobs = np.asarray(jobs, dtype=int)
        out = np.empty((jobs.size, 5))
        for j in np.unique(jobs):
            on = jobs == j
            out[on] = self.drives[j].equilibrium(np.full(int(on.sum()), self.programs[j].spindle_speed))
        return out

    def _max_depth(self, program: MachiningProgram) -> float:
        """The program's deepest cut below the stock's top [m]."""
        top = float(self.stock.heights.max())
        tips = [seg.trajectory.path.point(np.linspace(0, seg.trajectory.path.length, 5))[:, 2]
                for tp in program.passes for seg in tp.segments if seg.kind == CUT]
        return max(top - float(np.min(np.concatenate(tips))), 0.0) if tips else 0.0

    def _nominal_damping(self, program: MachiningProgram) -> float:
        """Equivalent viscous term of the load the contact controller is tuned for.

        A machine's speed controllers are tuned once for the machine, not per material: for
        the motor's ``design_load`` at the program's speed, beta - b = T / omega (the thesis's
        eq. 5.41 with a nominal load).
        """
        return self.motor.design_load / program.spindle_speed

    # ------------------------------------------------------------------ one pass
    def run_pass(self, rng, rows=None) -> PassResult:
        """Run the next pass of the program for all N machines, or only for machines ``rows``
        (one-pass programs; the others keep their state). The result holds those machines.

        ``rng``: one ``numpy.random.Generator`` per machine run (a sequence), so that machine
        k of a batch gets exactly what a single-machine run with the same generator gets; a
        single Generator is drawn from machine after machine. Machines on different jobs of
        a job mix cannot share one result: :meth:`run_parts`.
        """
        selected = self.state.job if rows is None else self.state.job[np.asarray(rows, dtype=int)]
        if np.unique(selected).size > 1:
            raise ValueError("the machines are on different jobs of the job mix; use run_parts")
        if rows is None:
            result = self._run_pass(self.state, rng)
        else:
            if len(self.program.passes) != 1:
                raise ValueError("running a subset of machines needs a one-pass program")
            rows = np.asarray(rows, dtype=int)
            part = self.state.take(rows)
            result = self._run_pass(part, rng)
            self.state.put(rows, part)
        self.pass_index += 1
        return result

    def run_parts(self, rngs, rows=None) -> list["PartGroup"]:
        """One part on each machine of ``rows`` (default all), grouped by job: a list of
        :class:`PartGroup` (job, machine rows, PassResult of those machines), ``rngs`` one
        Generator per row of ``rows``. Each machine's numbers are those of a run of that
        machine alone."""
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=int)
        rngs = list(rngs)
        if len(rngs) != rows.size:
            raise ValueError(f"rngs must hold one Generator per row ({rows.size}), got {len(rngs)}")
        jobs = self.state.job[rows]
        groups = []
        for j in np.unique(jobs):
            where = np.flatnonzero(jobs == j)
            if where.size == self.n and np.array_equal(rows, np.arange(self.n)):  # every machine, in order
                groups.append(PartGroup(int(j), rows, self._run_pass(self.state, list(rngs))))
                continue
            part = self.state.take(rows[where])
            groups.append(PartGroup(int(j), rows[where], self._run_pass(part, [rngs[i] for i in where])))
            self.state.put(rows[where], part)
        self.pass_index += 1
        return groups

    def _run_pass(self, st: MachineState, rng) -> PassResult:
        """One pass of the machines of ``st`` (updated in place)."""
        rngs = [rng] * st.n if isinstance(rng, np.random.Generator) else list(rng) if isinstance(rng, (list, tuple)) else []
        if len(rngs) != st.n or not all(isinstance(g, np.random.Generator) for g in rngs):
            raise ValueError(f"rng must be a numpy.random.Generator or {st.n} of them, got {rng!r}")
        job = int(st.job[0])
        program, cfg, drive = self.programs[job], self.config, self.drives[job]
        self._next_blank(st, rngs)
        k_pass = self.pass_index % len(program.passes)
        if k_pass == 0 and self.pass_index > 0:
            st.heights[:] = self.stock.heights  # the next part of the batch
        toolpath = program.passes[k_pass]
        fs = cfg.sample_rate
        if (job, k_pass) not in self._samples:
            self._samples[(job, k_pass)] = toolpath.sample(fs)
        samples = self._samples[(job, k_pass)]
        n, s_total = st.n, samples.t.size
        zmap = ZMap(st.heights, self.stock.x0, self.stock.y0, self.stock.resolution, self.stock.floor, self.stock.pose,
                    self.stock.setup)
        # the shared tables; the machines' own usage counters (dicts, updated in place)
        tables = MomentTables(n, shared=self._tables, usage=list(st.usage))
        omega = program.spindle_speed
        # the loads are written on cutting samples only; depth, VB and the wear clock (and
        # contact) on every sample, segment by segment
        fields = {name: np.zeros((n, s_total)) for name in ("load", "tangential", "normal", "fx", "fy")}
        fields.update({name: np.empty((n, s_total)) for name in ("depth", "vb", "clock")})
        contact = np.zeros((n, s_total), dtype=bool)
        removed = np.zeros(n)
        clock = np.array([law.clock(v) for law, v in zip(st.wear_laws, st.vb)])
        theta0 = st.theta.copy()
        # the pass's edge coefficients and flute terms (the blank, the tool, its chips: fixed
        # within a pass)
        edges = self._edges(st) if cfg.load_model == "physical" else None
        for plan in self._plans(job, k_pass, samples, toolpath, zmap.resolution):
            cached = self._parts.get((job, k_pass, plan.index)) if plan.cut else None
            if cached is not None and not (st.heights == cached.before).all():
                cached = None  # the parts on the machines are not the part this was cached for
            if plan.cut and cached is None and (st.heights == st.heights[:1]).all():
                cached = self._part_state(job, k_pass, plan, st.heights[0])  # one part for every machine
            clock = self._segment(st, zmap, tables, samples, plan, omega, theta0, clock, fields, contact, job, cached,
                                  edges)
            if plan.cut:
                if cached is None:
                    removed += self._remove(zmap, plan.segment)
                else:
                    st.heights[:] = cached.after
                    removed += cached.removed
        st.usage[:] = objects(tables.usage)  # counters that grew were replaced
        st.vb[:] = fields["vb"][:, -1]
        dt = 1.0 / fs
        off_speed = np.abs(st.spindle_state[:, 1] - omega) > SPEED_CHANGE_TOLERANCE * omega
        if off_speed.any():  # a part at another speed: the spindle changes speed between parts
            st.spindle_state[off_speed] = drive.equilibrium(np.full(int(off_speed.sum()), omega))
        load = self._drive_load(st, fields["load"], omega)
        if not np.isfinite(load).all():
            raise ValueError(f"the load of pass {self.pass_index} is not finite (an effect's drive_load?)")
        response = drive.respond(np.full((n, s_total), omega), load, contact, st.spindle_state.copy())
        st.spindle_state[:] = response.final_state
        time = st.time[:, None] + samples.t[None, :]
        channels = cfg.channels
        signals = PassSignals(response, fields, samples, self.machine)
        true = np.stack([CHANNELS[name].truth(signals) for name in channels])
        sensed = self._sense(st, true, time, rngs)
        cutting_time = contact.sum(axis=1) * dt
        st.time[:] = st.time + samples.t[-1] + dt
        st.cut_time[:] = st.cut_time + cutting_time
        st.theta[:] = np.mod(theta0 + omega * (samples.t[-1] + dt), 2 * np.pi)
        self._after_pass(st, rngs, samples.t[-1] + dt)
        self._next_job(st, rngs)
        life_used = 100.0 * fields["clock"] / np.array([law.clock_to_limit for law in st.wear_laws])[:, None]
        if cfg.load_model == "physical":
            beta = physical_beta(fields["load"], omega, self.motor.viscous_friction)
        else:
            beta = self.motor.viscous_friction + fields["load"] / omega  # eq. 5.46, SI torque
        result = PassResult(
            pass_index=self.pass_index, t=samples.t, time=time, position=samples.position,
            position_base=self._base_positions(job, k_pass, samples),
            programmed_cut=samples.cutting, feed=samples.feed,
            signals=dict(zip(channels, sensed)), true_signals=dict(zip(channels, true)),
            true_torque=response.motor_torque, true_speed=response.speed, true_current=response.current,
            voltage=response.voltage, load_torque=fields["load"], contact=contact, depth=fields["depth"],
            tangential=fields["tangential"], normal=fields["normal"], fx=fields["fx"], fy=fields["fy"], beta=beta, vb=fields["vb"],
            tool_life_used=life_used, flute_wear=st.flute_wear.copy(), removed_volume=removed, cutting_time=cutting_time,
            saturated=response.saturated, stalled=response.stalled,
        )
        return result
    def _after_pass(self, st: MachineState, rngs, duration: float) -> None:
        """The effects' per-pass draws and state after a pass of ``duration`` [s] (e.g.
        chipping, the spindle's warm-up)."""
        for effect, spec in self._effects:
            if spec.enabled:
                effect.after_pass(spec, st, rngs, duration)

    def _next_job(self, st: MachineState, rngs) -> None:
        """The job of each machine's next part, drawn from the job mix (one draw per machine
        from its Generator; none for a single program)."""
        if len(self.programs) == 1:
            return
        for k in range(st.n):
            st.job[k] = rngs[k].choice(len(self.programs), p=self.job_weights)
    # ------------------------------------------------------------------ run to failure
    def run_to_failure(self, rng, max_passes: int = 10_000, progress: bool = False,
                       record_signals: bool = False) -> RunResult:
        """Passes until every machine's VB reaches its tool's VB_limit, or ``max_passes``."""
        from tqdm.auto import tqdm

        failed = np.full(self.n, -1)
        t_fail = np.full(self.n, np.nan)
        rows: list[dict[str, np.ndarray]] = []
        kept: list[PassResult] = []
        samples = 0
        simulated = 0.0
        bar = tqdm(total=max_passes, disable=not progress, desc="passes", unit="pass")
        try:
            for _ in range(max_passes):
                res = self.run_pass(rng)
                rows.append(res.summary())
                samples += res.t.size
                simulated += res.t.size / self.config.sample_rate
                if record_signals:
                    kept.append(res)
                reached = (res.vb_max_end >= self.vb_limit) & (failed < 0)
                failed[reached] = len(rows) - 1  # the row of the summaries
                t_fail[reached] = self.cut_time[reached]
                bar.update(1)
                bar.set_postfix(vb_um=f"{1e6 * self.vb.min():.0f}-{1e6 * self.vb.max():.0f}")
                if np.all(failed >= 0):
                    break
        finally:
            bar.close()
        summaries = {key: np.stack([r[key] for r in rows]) for key in rows[0]}
        return RunResult(summaries, failed, t_fail, kept if record_signals else None, simulated, samples)
