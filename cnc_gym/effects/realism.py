"""Realisms: which shop-floor effects a run has, and the draws of a new tool.

The effects themselves -- parameters, draws, per-machine state, what each contributes to a
pass, its ``info`` entries and its corner of the observation bounds -- are one module each
in :mod:`cnc_gym.effects` (the table of the built-in seven is there). :class:`Realism`
bundles one parameter set per effect, each with its own switch (``enabled``):
``REALISMS["clean"]`` turns every effect off (the physics of cnc-gym 0.1: tools differ only by
wear rate, material strength, initial wear and noise level); ``REALISMS["shop"]`` has every
built-in effect at its default spread; ``Realism.with_effect`` switches a registered plug-in
effect on. :class:`ToolDraws` holds what a new tool draws, :func:`draw_tool` draws it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from cnc_gym._util.validation import lookup
from cnc_gym.effects import (BUILT_IN, Chipping, EdgeHazard, EdgeSpread, MaterialBatches, Runout,  # noqa: F401
                             SensorDrift, SpindleThermal, WearShape, get_effect, registered)
from cnc_gym.effects.base import EPISODE_DRAWS, EffectSpec
from cnc_gym.effects.hazard import MAX_HAZARD_EXPONENT  # noqa: F401 (re-exported)
from cnc_gym.effects.sensors import SECONDS_PER_HOUR  # noqa: F401 (re-exported)


#: The built-in effects (``cnc_gym.effects``), in registry order.
EFFECTS = BUILT_IN


@dataclass(frozen=True)
class Realism:
    """Every built-in effect's parameters, each with its switch (``cnc_gym.effects``), and
    the plug-in effects switched on (``extra``: (name, parameters) pairs of registered
    effects; :meth:`with_effect`). ``realism.NAME`` is effect NAME's parameters."""

    name: str = "shop"
    runout: Runout = Runout()
    edge_spread: EdgeSpread = EdgeSpread()
    material: MaterialBatches = MaterialBatches()
    thermal: SpindleThermal = SpindleThermal()
    sensors: SensorDrift = SensorDrift()
    wear_shape: WearShape = WearShape()
    chipping: Chipping = Chipping()
    extra: tuple = ()

    def __post_init__(self) -> None:
        for name in EFFECTS:
            kind = get_effect(name).spec_type
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        if not isinstance(self.extra, (tuple, list)) or not all(isinstance(p, (tuple, list)) and len(p) == 2
                                                                for p in self.extra):
            raise ValueError(f"extra must hold (name, parameters) pairs, got {self.extra!r}")
        seen = set(EFFECTS)
        for name, spec in self.extra:
            effect = get_effect(name)  # ValueError naming the registered effects
            if name in seen:
                raise ValueError(f"effect {name!r} is given twice")
            if hasattr(Realism, name):
                raise ValueError(f"an effect cannot be named {name!r}: a Realism attribute")
            if not isinstance(spec, effect.spec_type):
                raise ValueError(f"{name} must be a {effect.spec_type.__name__}, got {spec!r}")
            try:
                hash(spec)
            except TypeError:
                raise ValueError(f"{name}'s parameters must be hashable (a frozen dataclass), got {spec!r}") from None
            seen.add(name)
        order = list(registered())
        extra = tuple(sorted(((n, s) for n, s in self.extra), key=lambda pair: order.index(pair[0])))
        object.__setattr__(self, "extra", extra)

    def __getattr__(self, name: str):  # a plug-in effect's parameters
        if name.startswith("__") or name == "extra":
            raise AttributeError(name)
        for effect, spec in self.__dict__.get("extra", ()):
            if effect == name:
                return spec
        raise AttributeError(f"realism {self.__dict__.get('name')!r} has no effect {name!r}")

    def specs(self) -> dict[str, EffectSpec]:
        """Effect name -> its parameters: the built-in ones, then the plug-ins, in registry order."""
        given = {name: getattr(self, name) for name in EFFECTS}
        for name, spec in self.extra:
            get_effect(name)  # a plug-in must be registered in every process that runs it
            given[name] = spec
        return {name: given[name] for name in registered() if name in given}

    def active(self) -> list:
        """(effect, parameters) of every effect of this realism (on or off), in registry order."""
        return [(get_effect(name), spec) for name, spec in self.specs().items()]

    def with_effect(self, name: str, spec: EffectSpec | None = None) -> "Realism":
        """This realism with the registered plug-in effect ``name`` at ``spec`` (default:
        its default parameters, switched on)."""
        if name in EFFECTS:
            raise ValueError(f"{name!r} is a built-in effect: dataclasses.replace(realism, {name}=...)")
        spec = get_effect(name).default() if spec is None else spec
        return replace(self, extra=tuple((n, s) for n, s in self.extra if n != name) + ((name, spec),))

    @classmethod
    def off(cls, name: str = "clean") -> "Realism":
        """Every built-in effect switched off (and no plug-in)."""
        base = cls()
        return cls(name, **{e: replace(getattr(base, e), enabled=False) for e in EFFECTS})

    @property
    def any(self) -> bool:
        return any(spec.enabled for spec in self.specs().values())

    def only(self, effect: str, factor: float = 1.0) -> "Realism":
        """Just built-in ``effect`` on (its spread x ``factor``): the robustness profile's cases."""
        if effect not in EFFECTS:
            raise ValueError(f"effect must be one of {EFFECTS}, got {effect!r}")
        out = Realism.off(f"{effect}x{factor:g}")
        return replace(out, **{effect: replace(getattr(Realism(), effect).scaled(factor), enabled=True)})

    def info(self) -> dict:
        """Switches of the effects (for ``info``)."""
        return {"realism": self.name, **{f"{e}_enabled": spec.enabled for e, spec in self.specs().items()}}


REALISMS: dict[str, Realism] = {"clean": Realism.off("clean"), "shop": Realism("shop")}
DEFAULT_REALISM = "shop"


def get_realism(realism) -> Realism:
    """A :class:`Realism` by name (``REALISMS``) or as given."""
    if isinstance(realism, Realism):
        return realism
    if not isinstance(realism, str):
        raise ValueError(f"realism must be one of {sorted(REALISMS)} or a Realism, got {realism!r}")
    return lookup(REALISMS, realism, "realism")


# --------------------------------------------------------------------------- per-tool draws

def _by_rank() -> list:
    return sorted((e for e in registered().values() if e.tool_draws), key=lambda e: e.draw_rank)


def _neutral() -> dict:
    """Every registered draw's neutral value, in draw order."""
    return {name: value for e in _by_rank() for name, value in e.tool_draws.items()}


class ToolDraws:
    """What a new tool (and its cold spindle, its sensor calibration) draws: every
    registered effect's per-tool draws (``Effect.tool_draws``), each the effect's neutral
    value unless given -- for the built-ins ``runout`` (offset e [m], phase lambda [rad]),
    ``edge_factors`` (on K_tc, K_rc, K_te, K_re), ``wear_shape`` (on the break-in and
    acceleration gains), ``thermal_rise`` [K], ``thermal_tau`` [s], ``sensor_gain`` and
    ``sensor_offset`` (per channel). Immutable; ``draws.NAME`` reads one."""

    __slots__ = ("_given",)

    def __init__(self, **draws) -> None:
        neutral = _neutral()
        unknown = sorted(set(draws) - set(neutral))
        if unknown:
            raise ValueError(f"no registered effect draws {unknown}; the draws are {sorted(neutral)}")
        # only what differs from the neutral tool: equality and hash do not depend on which
        # effects were registered when the draws were made
        object.__setattr__(self, "_given", {name: draws[name] for name in neutral
                                            if name in draws and draws[name] != neutral[name]})

    def __getattr__(self, name: str):
        given = object.__getattribute__(self, "_given")
        if name in given:
            return given[name]
        neutral = _neutral()
        if name in neutral:
            return neutral[name]
        raise AttributeError(f"ToolDraws has no draw {name!r}")

    def __setattr__(self, name, value):
        raise AttributeError("ToolDraws is immutable: use replace()")

    def __eq__(self, other) -> bool:
        return isinstance(other, ToolDraws) and self._given == other._given

    def __hash__(self) -> int:
        return hash(frozenset(self._given.items()))

    def __repr__(self) -> str:
        return "ToolDraws(" + ", ".join(f"{k}={v!r}" for k, v in self._given.items()) + ")"

    def __reduce__(self):
        return (_tool_draws, (dict(self._given),))

    def replace(self, **changes) -> "ToolDraws":
        return ToolDraws(**{**self._given, **changes})

    def of(self, effect) -> dict:
        """The draws of ``effect``."""
        return {name: self._given.get(name, value) for name, value in effect.tool_draws.items()}

    def as_info(self) -> dict:
        out = {}
        for effect in _by_rank():
            out.update(effect.tool_info(self.of(effect)))
        return out

    @classmethod
    def from_info(cls, info: dict) -> "ToolDraws":
        """The draws back from a tool's ``info`` entries (a recorded life's ``draws``)."""
        out = {}
        for effect in _by_rank():
            out.update(effect.tool_from_info(info))
        return cls(**out)

    def wear_law(self, law):
        """The tool's wear law: ``law`` as the tool's draws shape it."""
        for effect in registered().values():
            law = effect.wear_law(self.of(effect), law)
        return law


def _tool_draws(values: dict) -> ToolDraws:
    return ToolDraws(**values)


def draw_tool(realism: Realism, rng: np.random.Generator, channels) -> ToolDraws:
    """A new tool's draws, in a fixed order from ``rng`` (the effects' ``draw_rank``); an
    effect that is off draws nothing (so ``clean`` draws nothing at all). ``channels``: the
    sensed channels."""
    specs = realism.specs()
    out = {}
    for effect in _by_rank():
        spec = specs.get(effect.name)
        if spec is not None and spec.enabled:
            out.update(effect.draw(spec, rng, channels))
    return ToolDraws(**out)


def sensor_chain_kwargs(realism: Realism, draws: ToolDraws, channels) -> dict:
    """Keyword arguments of ``sensors.SensorModel`` for the realism's sensor chain (empty
    when no effect on changes the chain)."""
    out = {}
    for effect, spec in realism.active():
        if spec.enabled:
            part = effect.sensor_chain(spec, draws.of(effect), channels)
            shared = sorted(set(out) & set(part))
            if shared:
                raise ValueError(f"effect {effect.name!r} sets the sensor chain's {shared}, set by another effect too")
            out.update(part)
    return out


def none_draw_names() -> tuple[str, ...]:
    """The draws whose neutral value is None (a recorded life stores them as empty arrays)."""
    return tuple(name for name, value in _neutral().items() if value is None)


def tool_draw_names() -> tuple[str, ...]:
    """The tool-level draws of ``info["scenario"]`` (the episode's, then every registered effect's)."""
    return EPISODE_DRAWS + tuple(ToolDraws().as_info())


def pass_draw_names() -> tuple[str, ...]:
    """The per-pass scalar draws of ``info["scenario"]`` (every registered effect's, then the job)."""
    return tuple(name for e in registered().values() for name in e.pass_draws) + ("job",)
