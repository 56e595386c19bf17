"""Named scenarios for the environments: a machine, a tool, a material, a part program, and
the spread that ``randomize=True`` draws per episode.

| name | tool | material | cut | spindle | machine |
|---|---|---|---|---|---|
| ``steel-slot`` (default) | Ø20 mm carbide 4-flute | C45 | slot 40 mm, a_p 3 mm, f_z 0.08 mm | 200 rad/s (120 m/min) | machining-centre |
| ``aluminium-side`` | Ø10 mm carbide 4-flute | Al6061 | side milling a_e 2 mm, a_p 8 mm, f_z 0.05 mm | 400 rad/s | machining-centre |
| ``nasa-cast-iron`` | 70 mm face mill, 6 inserts | NASA cast iron | a_p 1.5 mm, 0.5 mm/rev, 200 m/min | 95.2 rad/s | nasa-mc510v |
| ``nasa-steel`` | 70 mm face mill, 6 inserts | NASA steel J45 | a_p 0.75 mm, 0.25 mm/rev, 200 m/min | 95.2 rad/s | nasa-mc510v |
| ``thesis`` | thesis Ø20 mm cutter | C45 | Table 4.1 line into an inclined block, thesis beta model | 200 rad/s | thesis |
| ``job-shop`` | Ø20 mm carbide 4-flute | C45 | each part one of ``JOB_SHOP_MIX``: slots, side milling, a contour with arcs, a pocket, face milling (G-code parts) | 180-250 rad/s | machining-centre |

Every scenario cuts one part per pass (one step of the environment), so that N machines of a
vector environment stay at the same point of the program whatever their tools' history. In
``job-shop`` consecutive parts differ: after each part the next job is drawn from the mix
(from the machine's Generator); the first one with the episode's draws.

Randomisation per episode (``EpisodeParams``, drawn by :func:`draw_episode` from the env's
``np_random``): tool-to-tool wear-rate multiplier U(1 - 0.3, 1 + 0.3); work-material strength
(k_c1.1 and the wear-land stress) x U(1 - 0.05, 1 + 0.05), the spread of a steel grade's
tensile strength; initial wear U(0, 20 um); sensor noise level x U(0.5, 2).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from cnc_gym._util.validation import finite_scalar, lookup, positive_int
from cnc_gym.process.contact import ZMap
from cnc_gym.process.materials import MATERIALS, Material, get_material, get_tool
from cnc_gym.shop.programs import (block, feed_rate, gcode_program, gcode_rotary, part_path, pocket_program, side_program, slot_program,
                              thesis_program, thesis_stock)
from cnc_gym.machine.features import PartConditions
from cnc_gym.effects.realism import Realism, ToolDraws, draw_tool, get_realism, sensor_chain_kwargs
from cnc_gym.machine.sensors import DEFAULT_CHANNELS, SensorModel
from cnc_gym.sim.simulator import MachiningProgram, MachiningSimulator, SimulationConfig, get_machine
from cnc_gym.process.wear import WEAR_PRESETS, WearLaw

MM = 1e-3
#: Material ids observed by agents: the catalogue's names in sorted order.
MATERIAL_IDS = {name: k for k, name in enumerate(sorted(MATERIALS))}


@dataclass(frozen=True)
class Randomization:
    """Spreads drawn per episode when ``randomize=True``."""

    wear_rate_spread: float = 0.3
    strength_spread: float = 0.05
    initial_vb_max: float = 20e-6
    noise_scale_range: tuple[float, float] = (0.5, 2.0)

    def __post_init__(self) -> None:
        for name in ("wear_rate_spread", "strength_spread"):
            value = finite_scalar(name, getattr(self, name), nonnegative=True)
            if value >= 1.0:
                raise ValueError(f"{name} must lie in [0, 1), got {value}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "initial_vb_max", finite_scalar("initial_vb_max", self.initial_vb_max, nonnegative=True))
        lo, hi = (finite_scalar(f"noise_scale_range[{k}]", v, nonnegative=True)
                  for k, v in enumerate(tuple(self.noise_scale_range)))
        if hi < lo:
            raise ValueError(f"noise_scale_range must be (low, high) with low <= high, got {self.noise_scale_range}")
        object.__setattr__(self, "noise_scale_range", (lo, hi))


KINDS = ("slot", "side", "pocket", "thesis")


@dataclass(frozen=True)
class Job:
    """One part of a job mix: its path kind (``KINDS`` but "thesis"), spindle speed
    [rad/s], feed per tooth [m], axial and radial depth [m] (radial: side milling only) and
    its share of the mix."""

    name: str
    kind: str
    spindle_speed: float
    feed_per_tooth: float
    depth: float
    radial_depth: float = 0.0
    weight: float = 1.0
    #: a G-code program (a part-library name or a file) whose moves the job cuts; its S must be
    #: ``spindle_speed``; kind and depths are then the job's declared programmed conditions
    gcode: str = ""

    def __post_init__(self) -> None:
        if self.gcode:
            part_path(self.gcode)
        if self.kind not in KINDS[:3]:
            raise ValueError(f"kind must be one of {KINDS[:3]}, got {self.kind!r}")
        for name in ("spindle_speed", "feed_per_tooth", "depth", "weight"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), positive=True))
        object.__setattr__(self, "radial_depth", finite_scalar("radial_depth", self.radial_depth, nonnegative=True))
        if self.kind == "side" and self.radial_depth <= 0:
            raise ValueError(f"a side-milling job needs radial_depth > 0, got {self.radial_depth}")


@dataclass(frozen=True)
class Scenario:
    """A named machining scenario (see the module table). With ``jobs``, consecutive parts
    differ: each part is one of the jobs, drawn by weight (the scenario's own kind, speed,
    feed and depths are those of its first job)."""

    name: str
    description: str
    tool: str
    material: str
    wear: str
    machine: str
    kind: str  # "slot", "side" or "thesis"
    spindle_speed: float
    feed_per_tooth: float = 0.0
    depth: float = 0.0
    radial_depth: float = 0.0
    length: float = 40 * MM
    width: float = 30 * MM
    top: float = 20 * MM
    resolution: float = 0.25 * MM
    sample_rate: float = 5000.0
    load_model: str = "physical"
    pass_budget: int = 1000
    wear_life_factor: float = 1.0  # scales the wear preset's Taylor life (uncalibrated materials)
    randomization: Randomization = Randomization()
    jobs: tuple = ()
    gcode: str = ""  # a G-code part (library name or file) instead of the kind's generated program

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        if isinstance(self.jobs, (str, bytes)) or not all(isinstance(j, Job) for j in self.jobs):
            raise ValueError(f"jobs must be Job's, got {self.jobs!r}")
        object.__setattr__(self, "jobs", tuple(self.jobs))  # hashable: scenarios key caches
        if self.wear not in WEAR_PRESETS:
            raise ValueError(f"wear must be one of {sorted(WEAR_PRESETS)}, got {self.wear!r}")
        for name in ("spindle_speed", "length", "width", "resolution", "sample_rate", "wear_life_factor"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), positive=True))
        for name in ("feed_per_tooth", "depth", "radial_depth"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), nonnegative=True))
        object.__setattr__(self, "top", finite_scalar("top", self.top))
        object.__setattr__(self, "pass_budget", positive_int("pass_budget", self.pass_budget))
        if not isinstance(self.randomization, Randomization):
            raise ValueError(f"randomization must be a Randomization, got {self.randomization!r}")

    def program(self) -> MachiningProgram:
        tool = get_tool(self.tool).geometry
        if self.gcode:
            return gcode_program(self.gcode, self.tool, self.spindle_speed)
        if self.kind == "thesis":
            return thesis_program(self.spindle_speed)
        feed = feed_rate(self.feed_per_tooth, tool.flutes, self.spindle_speed)
        if self.kind == "slot":
            return slot_program(self.length, self.width, self.top, self.depth, tool.diameter, feed, self.spindle_speed, slots=1)
        if self.kind == "pocket":
            return pocket_program(self.length, self.width, self.top, self.depth, tool.diameter, feed, self.spindle_speed)
        return side_program(self.length, self.width, self.top, self.depth, self.radial_depth, tool.diameter, feed,
                            self.spindle_speed, passes=1)

    def stock(self) -> ZMap:
        """The blank of every part: the block, posed at the G-code part's A/B (3+2) if it has one."""
        if self.kind == "thesis":
            return thesis_stock(self.resolution)
        rotary = self.rotary()
        if rotary != (0.0, 0.0):
            from cnc_gym.sim.stock import posed_stock

            return posed_stock(self.length, self.width, self.top, rotary, self.resolution)
        return block(self.length, self.width, self.top, self.resolution)

    def rotary(self) -> tuple:
        """(A, B) [rad] of the G-code part(s); a job mix shares one blank, so its parts must
        share one pose."""
        sources = [j.gcode for j in self.jobs] if self.jobs else [self.gcode]
        poses = {gcode_rotary(g, self.tool) if g else (0.0, 0.0) for g in sources}
        if len(poses) > 1:
            raise ValueError(f"the jobs of {self.name!r} pose the blank differently (A/B {sorted(poses)}); "
                             f"a job mix cuts one blank in one setup")
        return poses.pop()

    def wear_law(self) -> WearLaw:
        law = WEAR_PRESETS[self.wear]
        if self.wear_life_factor == 1.0:
            return law
        taylor = replace(law.taylor, life_ref=law.taylor.life_ref * self.wear_life_factor)
        return replace(law, taylor=taylor)

    def config(self, channels=DEFAULT_CHANNELS) -> SimulationConfig:
        return SimulationConfig(sample_rate=self.sample_rate, load_model=self.load_model, channels=tuple(channels))

    def job_scenarios(self) -> tuple["Scenario", ...]:
        """Each job as a one-part scenario (the scenario itself when it has no job mix)."""
        if not self.jobs:
            return (self,)
        return tuple(replace(self, name=f"{self.name}:{j.name}", kind=j.kind, spindle_speed=j.spindle_speed,
                             feed_per_tooth=j.feed_per_tooth, depth=j.depth, radial_depth=j.radial_depth, jobs=(),
                             gcode=j.gcode)
                     for j in self.jobs)

    @property
    def job_weights(self) -> np.ndarray:
        weights = np.array([j.weight for j in self.jobs] or [1.0])
        return weights / weights.sum()

    def part(self) -> PartConditions:
        """What the CNC knows of the scenario's part from its program."""
        geometry = get_tool(self.tool).geometry
        feed = max(seg.feed for tp in self.program().passes for seg in tp.segments if seg.kind == "cut")
        radial = self.radial_depth if self.kind == "side" else geometry.diameter  # slots and pockets: full width
        return PartConditions(self.spindle_speed, float(feed), self.depth, float(radial), self.material_id, self.kind,
                              geometry.flutes)

    @property
    def material_id(self) -> int:
        return MATERIAL_IDS[self.material]

    def parameters(self) -> dict:
        """The scenario's numbers, for ``info`` (plain Python types)."""
        return {
            "name": self.name, "kind": self.kind, "tool": self.tool, "material": self.material, "machine": self.machine,
            "spindle_speed": self.spindle_speed, "feed_per_tooth": self.feed_per_tooth, "depth": self.depth,
            "radial_depth": self.radial_depth, "sample_rate": self.sample_rate, "load_model": self.load_model,
            "gcode": self.gcode,
        }


NASA_OMEGA = 200.0 / 60.0 / 0.035  # 200 m/min on the 70 mm face mill [rad/s]
#: The nasa scenarios' blank length along the feed [m]: NASA's workpiece was 483 x 178 x 51 mm
#: (Agogino & Goebel 2007); case 1's current holds its full level for 20.8 s, which is the
#: 178 mm side less the cutter's 35 mm entry at the feed the data's own lines give (the spindle at
#: 13.6 Hz, 0.5 mm/rev: 6.8 mm/s, 21 s). At the published 200 m/min (15.16 Hz) the twin holds it
#: 19.1 s of a 34 s pass. cnc-gym 0.3.0 had 60 mm, shorter than the cutter: passes of entry and
#: exit (docs/model.md sec. 6.4).
NASA_BLANK_LENGTH = 178 * MM

#: The job-shop scenario's job mix (Ø20 mm carbide end mill, C45): cutting speeds 108-150
#: m/min and feeds 0.05-0.10 mm/tooth, within a tool maker's range for coated carbide in
#: medium-carbon steel (e.g. Sandvik / Walter catalogue start values, 100-250 m/min,
#: 0.05-0.15 mm/tooth); slotting at a_p <= 0.15 D, side milling a_e 2-5 mm at a_p 5-8 mm.
#: Four jobs are the G-code part library's (``cnc_gym/shop/parts``): the slot, the contour with
#: arcs (side finishing round an R8-cornered boss), the pocket and the face milling.
JOB_SHOP_MIX = (
    Job("slot-rough", "slot", 200.0, 0.08 * MM, 3 * MM, weight=0.25, gcode="slot"),
    Job("slot-light", "slot", 250.0, 0.06 * MM, 2 * MM, weight=0.2),
    Job("side-finish", "side", 250.0, 0.05 * MM, 8 * MM, radial_depth=2 * MM, weight=0.2, gcode="contour"),
    Job("side-rough", "side", 180.0, 0.10 * MM, 5 * MM, radial_depth=5 * MM, weight=0.15),
    Job("pocket", "pocket", 200.0, 0.07 * MM, 2.5 * MM, weight=0.15, gcode="pocket"),
    Job("face", "side", 200.0, 0.08 * MM, 1 * MM, radial_depth=15 * MM, weight=0.05, gcode="face"),
)

SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario("steel-slot", "Ø20 mm carbide 4-flute slotting C45", "carbide-4f-d20", "C45", "steel", "machining-centre",
                 "slot", 200.0, feed_per_tooth=0.08 * MM, depth=3 * MM, width=20 * MM, pass_budget=1000),
        Scenario("aluminium-side", "Ø10 mm carbide 4-flute side milling Al6061", "carbide-4f-d10", "Al6061", "steel",
                 "machining-centre", "side", 400.0, feed_per_tooth=0.05 * MM, depth=8 * MM, radial_depth=2 * MM,
                 width=20 * MM, wear_life_factor=3.0, pass_budget=2000),
        Scenario("nasa-cast-iron", "NASA milling conditions: face milling cast iron", "face-mill-70-6", "nasa-cast-iron",
                 "cast_iron", "nasa-mc510v", "slot", NASA_OMEGA, feed_per_tooth=0.5 * MM / 6, depth=1.5 * MM,
                 length=NASA_BLANK_LENGTH, width=70 * MM, resolution=0.5 * MM, pass_budget=1000),
        Scenario("nasa-steel", "NASA milling conditions: face milling steel J45", "face-mill-70-6", "nasa-steel",
                 "steel", "nasa-mc510v", "slot", NASA_OMEGA, feed_per_tooth=0.25 * MM / 6, depth=0.75 * MM,
                 length=NASA_BLANK_LENGTH, width=70 * MM, resolution=0.5 * MM, pass_budget=1000),
        Scenario("thesis", "the thesis's Table 4.1 run with its beta model", "thesis-d20", "C45", "steel", "thesis",
                 "thesis", 200.0, resolution=0.5 * MM, load_model="thesis", pass_budget=200),
        Scenario("job-shop", "Ø20 mm carbide 4-flute on C45: a job mix of slots, side milling and pockets",
                 "carbide-4f-d20", "C45", "steel", "machining-centre", "slot", 200.0, feed_per_tooth=0.08 * MM,
                 depth=3 * MM, length=50 * MM, width=50 * MM, pass_budget=1500, jobs=JOB_SHOP_MIX),
    )
}
DEFAULT_SCENARIO = "steel-slot"


def gcode_scenario(base: Scenario, program, stock=None) -> Scenario:
    """``base`` (its machine, tool, material, wear and spreads) cutting G-code ``program``: a
    file or a part-library name, or a list of them (a job mix of equal weights), on a block
    ``stock`` = (length, width, height) [m] (default ``base``'s). What the CNC knows of such a
    part (its programmed conditions): the file's S and largest feed, the depth below the stock
    top of its lowest cutting move, path kind "pocket" (a general path) and the tool's
    diameter as radial depth (an upper bound: the file does not say)."""
    from pathlib import Path

    from cnc_gym.process.trajectory import CUT

    files = [program] if isinstance(program, (str, Path)) else program
    if not isinstance(files, (list, tuple)) or not files:
        raise ValueError(f"program must be a G-code file, a part-library name or a list of them, got {program!r}")
    if stock is None:
        length, width, top = base.length, base.width, base.top
    else:
        if not isinstance(stock, (tuple, list)) or len(stock) != 3:
            raise ValueError(f"stock must be (length, width, height) in m, got {stock!r}")
        length, width, top = (finite_scalar(f"stock[{k}]", v, positive=True) for k, v in enumerate(stock))
    geometry = get_tool(base.tool).geometry
    jobs = []
    for f in files:
        path = part_path(f)
        machining = gcode_program(path, base.tool)
        cuts = [seg for tp in machining.passes for seg in tp.segments if seg.kind == CUT]
        if not cuts:
            raise ValueError(f"program {path.name}: no feed moves (G1/G2/G3): nothing is cut")
        lowest = min(float(np.min(seg.trajectory.path.point(np.linspace(0.0, seg.trajectory.path.length, 9))[:, 2]))
                     for seg in cuts)
        rotary = gcode_rotary(path, base.tool)
        if rotary != (0.0, 0.0):  # a 3+2 part: the top of the posed blank
            from cnc_gym.sim.stock import posed_stock

            top_here = float(posed_stock(length, width, top, rotary, base.resolution).heights.max())
        else:
            top_here = top
        if lowest >= top_here:
            raise ValueError(f"program {path.name}: its lowest feed move is at z = {lowest:.4g} m, not below the stock "
                             f"top {top_here:.4g} m: it cuts air")
        feed = max(seg.feed for seg in cuts)
        f_z = feed * 2 * np.pi / (geometry.flutes * machining.spindle_speed)  # v_f = f_z N omega / 2 pi
        jobs.append(Job(path.stem, "pocket", machining.spindle_speed, f_z, top_here - lowest, gcode=str(path)))
    first = jobs[0]
    return replace(base, name=f"{base.name}:gcode", kind="pocket", spindle_speed=first.spindle_speed,
                   feed_per_tooth=first.feed_per_tooth, depth=first.depth, radial_depth=0.0, length=length, width=width,
                   top=top, jobs=tuple(jobs) if len(jobs) > 1 else (), gcode="" if len(jobs) > 1 else first.gcode)


def get_scenario(name: str) -> Scenario:
    """Scenario by name; ``KeyError`` listing the valid names otherwise."""
    return lookup(SCENARIOS, name, "scenario")


@dataclass(frozen=True)
class EpisodeParams:
    """What an episode draws: the tool's wear-rate multiplier, the material (strength spread
    applied), the new tool's wear [m], the sensor chain, the wear law (its shape drawn per
    tool) and the tool's shop-floor draws (``realism.ToolDraws``)."""

    rate_multiplier: float
    material: Material
    initial_vb: float
    sensors: SensorModel
    strength_factor: float
    noise_scale: float
    wear_law: WearLaw
    tool: ToolDraws = ToolDraws()
    job: int = 0  # the first part's job (index into Scenario.jobs)

    def as_info(self) -> dict:
        return {"rate_multiplier": self.rate_multiplier, "strength_factor": self.strength_factor,
                "initial_vb": self.initial_vb, "noise_scale": self.noise_scale, **self.tool.as_info()}


def episode(scenario: Scenario, *, rate_multiplier: float = 1.0, strength: float = 1.0, initial_vb: float = 0.0,
            noise: float = 1.0, noise_scale: float = 1.0, tool: ToolDraws = ToolDraws(),
            realism: Realism | str = "clean", channels=DEFAULT_CHANNELS) -> EpisodeParams:
    """An episode's parameters from its numbers -- the one recipe for the material's
    strength scaling (k_c1.1 and the wear-land stress), the sensor chain and the wear law's
    shape, used by :func:`draw_episode` and by estimators that simulate nominal tools."""
    realism = get_realism(realism)
    base = get_material(scenario.material)
    material = base if strength == 1.0 else replace(base, kc11=base.kc11 * strength, flank_stress=base.flank_stress * strength)
    chain = SensorModel.for_channels(channels, noise_scale=noise * noise_scale,
                                     **sensor_chain_kwargs(realism, tool, tuple(channels)))
    law = tool.wear_law(scenario.wear_law())  # its shape drawn per tool (effects.wear_shape)
    return EpisodeParams(rate_multiplier, material, initial_vb, chain, strength, noise_scale, law, tool)


def draw_episode(scenario: Scenario, rng: np.random.Generator, randomize: bool, noise: float,
                 realism: Realism | str = "clean", channels=DEFAULT_CHANNELS) -> EpisodeParams:
    """The episode's random parameters, drawn in a fixed order from ``rng``: the tool's
    wear rate, the material's strength, the initial wear, the noise level, then the
    realism's per-tool draws (none for ``clean``). ``randomize=False``: the nominal tool
    (no draws; the realism's per-part processes still run in the simulator)."""
    realism = get_realism(realism)
    if not randomize:
        return episode(scenario, noise=noise, realism=realism, channels=channels)
    r = scenario.randomization
    mult = float(rng.uniform(1 - r.wear_rate_spread, 1 + r.wear_rate_spread))
    strength = float(rng.uniform(1 - r.strength_spread, 1 + r.strength_spread))
    vb0 = float(rng.uniform(0.0, r.initial_vb_max))
    noise_scale = float(rng.uniform(*r.noise_scale_range))
    tool = draw_tool(realism, rng, tuple(channels))
    job = int(rng.choice(len(scenario.jobs), p=scenario.job_weights)) if scenario.jobs else 0
    return replace(episode(scenario, rate_multiplier=mult, strength=strength, initial_vb=vb0, noise=noise,
                           noise_scale=noise_scale, tool=tool, realism=realism, channels=channels), job=job)


def build_simulator(scenario: Scenario, episodes, *, wear_scale: float = 1.0, realism: Realism | str = "clean",
                    channels=DEFAULT_CHANNELS) -> MachiningSimulator:
    """The simulator of ``len(episodes)`` machines running ``scenario``, one episode's tool
    each -- the one scenario -> simulator recipe (the envs, the EKF's pass model)."""
    episodes = list(episodes)
    programs = tuple(job.program() for job in scenario.job_scenarios()) if scenario.jobs else scenario.program()
    return MachiningSimulator(
        programs, scenario.stock(), get_tool(scenario.tool), [p.material for p in episodes],
        [p.wear_law for p in episodes], get_machine(scenario.machine), n_machines=len(episodes),
        config=scenario.config(channels), sensors=[p.sensors for p in episodes],
        rate_multiplier=[p.rate_multiplier * wear_scale for p in episodes], initial_vb=[p.initial_vb for p in episodes],
        realism=get_realism(realism), tool_draws=[p.tool for p in episodes],
        job_weights=scenario.job_weights if scenario.jobs else None, jobs=[p.job for p in episodes],
    )


def reset_tools(sim, rows, episodes, *, wear_scale: float = 1.0) -> None:
    """New tools of ``episodes`` on machines ``rows`` of a simulator (or a MachinePool)."""
    episodes = list(episodes)
    sim.reset_machines(list(rows), initial_vb=[p.initial_vb for p in episodes],
                       rate_multiplier=[p.rate_multiplier * wear_scale for p in episodes],
                       materials=[p.material for p in episodes], wear_laws=[p.wear_law for p in episodes],
                       sensors=[p.sensors for p in episodes], tool_draws=[p.tool for p in episodes],
                       jobs=[p.job for p in episodes])
