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

from dataclasses import dataclass
from dataclasses import fields as dataclass_fields
from typing import Sequence

import numpy as np

from cnc_gym._validation import finite_scalar, positive_int
from cnc_gym.contact import (EngagementProfile, MomentTables, ZMap, cut_arc, cut_line, edge_cloud, engagement_lookup,
                             engagement_profile)
from cnc_gym.cutting import EdgeCoefficients, lookup_forces, physical_beta, thesis_beta
from cnc_gym.machine_state import MachineState, as_list, objects
from cnc_gym.machines import MACHINES, FeedDrive, Machine, get_machine  # noqa: F401 (re-exported)
from cnc_gym.materials import MM, Material, Tool
from cnc_gym.pass_plan import PartState, SegmentPlan, segment_plans, spread
from cnc_gym.program import MAX_BATCH_SAMPLES, MAX_PASS_SAMPLES, MachiningProgram, check_pass_size  # noqa: F401
from cnc_gym.realism import Realism, ToolDraws
from cnc_gym.results import PartGroup, PassResult, RunResult
from cnc_gym.noise import seed_from
from cnc_gym.sensors import CHANNELS, DEFAULT_CHANNELS, NOISELESS, SensorModel, check_channels  # noqa: F401 (re-exported)
from cnc_gym.sensors import measure_machines
from cnc_gym.spindle import SpindleDrive, SpindleMotor
from cnc_gym.trajectory import CUT, CircularPath, LinearPath
from cnc_gym.wear import WearLaw

LOAD_MODELS = ("physical", "thesis")
#: Machines whose engagement and forces are computed in one call (see _segment).
MACHINES_PER_CHUNK = 4
#: Largest commanded speed as a share of the motor's no-load speed V_max / k_e.
SPEED_HEADROOM = 0.9
#: A machine whose spindle turns more than this share away from the next part's commanded
#: speed changes speed first (it is set to the new speed's equilibrium: a job change).
SPEED_CHANGE_TOLERANCE = 0.05


@dataclass(frozen=True)
class SimulationConfig:
    """sample_rate [Hz] (>= 5 kHz by default); load_model "physical" or "thesis";
    axial_slices of the edge cloud;
    thesis_feed: the thesis's a [m] in A = a dh (thesis model only); channels: the sensed
    signals (``sensors.CHANNELS``), default torque, speed, current."""

    sample_rate: float = 5000.0
    load_model: str = "physical"
    axial_slices: int = 10
    thesis_feed: float = 20 * MM
    channels: tuple = DEFAULT_CHANNELS

    def __post_init__(self) -> None:
        object.__setattr__(self, "channels", check_channels(self.channels))
        object.__setattr__(self, "sample_rate", finite_scalar("sample_rate", self.sample_rate, positive=True))
        if self.load_model not in LOAD_MODELS:
            raise ValueError(f"load_model must be one of {LOAD_MODELS}, got {self.load_model!r}")
        for name in ("axial_slices",):
            object.__setattr__(self, name, positive_int(name, getattr(self, name)))


class MachiningSimulator:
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
        self.stock = ZMap(stock.heights.copy(), stock.x0, stock.y0, stock.resolution, stock.floor, machine.workpiece_pose)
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
        return ZMap(self.state.heights, s.x0, s.y0, s.resolution, s.floor, s.pose)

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
        zmap = ZMap(st.heights, self.stock.x0, self.stock.y0, self.stock.resolution, self.stock.floor, self.stock.pose)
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
        true = np.stack([self._true_signal(name, response, fields, samples) for name in channels])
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
        one = ZMap(heights[None].copy(), s.x0, s.y0, s.resolution, s.floor, s.pose)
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

    def _true_signal(self, name: str, response, fields, samples) -> np.ndarray:
        """(N, S) true value of channel ``name`` (``sensors.CHANNELS``) over the pass."""
        if name == "torque":
            return response.motor_torque
        if name == "speed":
            return response.speed
        if name == "current":
            return response.current
        if name == "power":
            return response.voltage * response.current  # armature electrical power V i [W]
        axis = {"feed_current_x": 0, "feed_current_y": 1}[name]
        force = fields["fx" if axis == 0 else "fy"]
        return self.machine.feed_drive.current(force, samples.velocity[None, :, axis], samples.acceleration[None, :, axis])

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
