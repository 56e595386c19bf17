"""The plug-in interface of a shop-floor effect, and the registry of effects.

An effect is one module: its parameters (an :class:`EffectSpec` subclass: a switch and its
spreads), and an :class:`Effect` that declares

* its per-tool draws (``tool_draws``: name -> the value of a tool without the effect), drawn
  by :meth:`Effect.draw` in the order of ``draw_rank``, and how they read in ``info``;
* its per-machine state (:meth:`Effect.state`: name -> (N, ...) array at its reset value),
  what a new tool writes there (:meth:`Effect.new_tools`) and what a new life resets
  (:meth:`Effect.restart`);
* what it contributes to a pass: before it (:meth:`Effect.before_pass`, per-part draws),
  factors on the linear-edge coefficients (:meth:`Effect.coefficient_factors`), per-flute
  chip-load offsets (:meth:`Effect.flute_chip`), the drive's load (:meth:`Effect.drive_load`),
  the sensor chain (:meth:`Effect.sensor_chain`), the wear law (:meth:`Effect.wear_law`), and
  after it (:meth:`Effect.after_pass`);
* its per-pass ``info`` entries (:meth:`Effect.pass_info`) and its corner of the observation
  bounds (:meth:`Effect.bound_draws`, :meth:`Effect.bound_strength`,
  :meth:`Effect.bound_state`).

Every hook has a neutral default, so an effect overrides only what it does. The simulator,
the envs, the episode recorder and the clairvoyant's truth go through these hooks and name
no effect; :func:`register` adds one (``cnc_gym.effects`` registers the built-in seven) and
``realism.Realism.with_effect`` switches it on in a realism.
"""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np

from cnc_gym._util.validation import finite_scalar, flag


def _range(name: str, value, *, nonnegative: bool = True) -> tuple[float, float]:
    if isinstance(value, (str, bytes)) or len(value) != 2:
        raise ValueError(f"{name} must be a (low, high) pair, got {value!r}")
    lo, hi = (finite_scalar(f"{name}[{k}]", v, nonnegative=nonnegative) for k, v in enumerate(value))
    if hi < lo:
        raise ValueError(f"{name} must have low <= high, got {value!r}")
    return lo, hi


class EffectSpec:
    """An effect's parameters (a frozen dataclass subclass): ``enabled`` a bool, the
    spreads finite and non-negative (``_signed`` ones may be negative; ``_ranges`` are
    (low, high) pairs; fields holding another parameter object are left to the subclass)."""

    _ranges: tuple = ()
    _signed: tuple = ()
    _spreads: tuple = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "enabled", flag("enabled", self.enabled))
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "enabled" or hasattr(value, "__dataclass_fields__"):
                continue
            if f.name in self._ranges:
                object.__setattr__(self, f.name, _range(f.name, value))
            elif isinstance(value, tuple):
                object.__setattr__(self, f.name, tuple(finite_scalar(f"{f.name}[{k}]", v) for k, v in enumerate(value)))
            else:
                object.__setattr__(self, f.name, finite_scalar(f.name, value, nonnegative=f.name not in self._signed))

    def scaled(self, factor: float):
        """The same effect with its spreads times ``factor`` (ranges about their centre)."""
        factor = finite_scalar("factor", factor, nonnegative=True)
        changes = {}
        for name in self._spreads:
            value = getattr(self, name)
            if name in self._ranges:
                mid, half = 0.5 * (value[0] + value[1]), 0.5 * (value[1] - value[0])
                changes[name] = (max(mid - factor * half, 0.0), mid + factor * half)
            else:
                changes[name] = value * factor
        return replace(self, **changes)


class Effect:
    """The hooks of one effect (every one neutral by default). ``st`` is a
    ``machine_state.MachineState`` (its ``effects`` dict holds this effect's state),
    ``spec`` this effect's parameters in the realism, ``rngs`` one Generator per machine."""

    #: The effect's name: its key in a realism and in ``info``'s switches.
    name: str = ""
    #: Its parameter class and default parameters.
    spec_type: type = EffectSpec
    #: Per-tool draws: name -> the value of a tool without the effect (tuples or floats).
    tool_draws: dict = {}
    #: Rank of this effect's per-tool draws (drawn in increasing rank from the episode's rng;
    #: the built-in effects take 0-4, a plug-in draws after them by default).
    draw_rank: int = 100
    #: Its per-pass scalar ``info`` entries (:meth:`pass_info`) that a recorded life keeps per pass.
    pass_draws: tuple = ()

    def default(self):
        """The effect's default parameters (its published spread, switched on)."""
        return self.spec_type()

    # --------------------------------------------------------------- per tool
    def draw(self, spec, rng: np.random.Generator, channels) -> dict:
        """A new tool's draws (only called when the effect is on), from ``rng`` in a fixed order."""
        return {}

    def tool_info(self, draws: dict) -> dict:
        """``info`` entries of a tool's draws (default: each draw, tuples as lists)."""
        return {name: list(v) if isinstance(v, tuple) else v for name, v in draws.items()}

    def tool_from_info(self, info: dict) -> dict:
        """The tool's draws back from its ``info`` entries (a recorded life)."""
        out = {}
        for name, neutral in self.tool_draws.items():
            value = info.get(name, neutral)
            if value is None or (neutral is None and np.size(value) == 0):
                out[name] = None  # a draw that is None when absent (recorded as an empty array)
            elif isinstance(neutral, tuple) or neutral is None:
                out[name] = tuple(float(v) for v in np.ravel(value))
            else:
                out[name] = float(value)
        return out

    # --------------------------------------------------------------- per machine
    def state(self, n: int, flutes: int, channels) -> dict:
        """This effect's per-machine state: name -> (n, ...) array at its reset value."""
        return {}

    def new_tools(self, st, rows, draws: list) -> None:
        """New tools on machines ``rows`` with their draws (one dict of this effect's draws
        per row). Default: a state field named as a draw takes the tool's draw, the others
        their reset value (:meth:`restart`)."""
        self.restart(st, rows)
        for name in self.tool_draws:
            if name in st.effects:
                st.effects[name][rows] = [d[name] for d in draws]

    def restart(self, st, rows) -> None:
        """A new life of the machines ``rows`` with their tools kept. Default: every state
        field that is not a tool draw back to its reset value."""
        fresh = self.state(st.n, st.flute_wear.shape[1], st.sensors[0].channels)  # the machines' sensed channels
        for name, value in fresh.items():
            if name not in self.tool_draws:
                st.effects[name][rows] = value[rows]

    # --------------------------------------------------------------- per pass
    def before_pass(self, spec, st, rngs) -> None:
        """Per-part draws before the pass (only when on)."""

    def coefficient_factors(self, spec, st) -> dict | None:
        """Factors (N, 1) on the linear-edge coefficients (``K_tc``, ``K_rc``, ``K_ac``,
        ``K_te``, ``K_re``, ``K_ae``, ``flank_stress``), or None for none (from the state:
        neutral when the effect is off)."""
        return None

    def flute_chip(self, spec, st, flutes: int) -> np.ndarray | None:
        """(N, F) chip-load offsets of the flutes [m] (``contact.engagement_moments``'s
        ``flute_chip``), or None (from the state)."""
        return None

    def drive_load(self, spec, st, load: np.ndarray, omega: float, motor) -> np.ndarray:
        """The load (N, S) as the drive's nominal loop sees it (only called when on)."""
        return load

    def after_pass(self, spec, st, rngs, duration: float) -> None:
        """After the pass of ``duration`` [s] (only when on): per-pass draws and state."""

    def sensor_chain(self, spec, draws: dict, channels) -> dict:
        """Keyword arguments of ``sensors.SensorModel`` for a tool (only when on)."""
        return {}

    def wear_law(self, draws: dict, law):
        """The tool's wear law given its draws."""
        return law

    # --------------------------------------------------------------- info and bounds
    def pass_info(self, st) -> dict:
        """``info`` entries of machine row 0 of ``st`` now (truth; scalars are recorded per pass)."""
        return {}

    def bound_draws(self, spec) -> dict:
        """The tool draws of the worst-case tool of the observation bounds (when on)."""
        return {}

    def bound_strength(self, spec) -> float:
        """The factor of the worst-case blank's strength (when on)."""
        return 1.0

    def bound_state(self, spec, st) -> None:
        """The worst-case state of the bounds' tool (when on)."""

    def sensor_bound(self, spec, channel: str, drifts: bool, sigmas: float) -> tuple[float, float]:
        """(gain, offset) of channel ``channel``'s worst calibration at ``sigmas`` standard
        deviations (when on); ``drifts``: the chain walks on that channel."""
        return 1.0, 0.0


_REGISTRY: dict[str, Effect] = {}
_BUILT_IN: set = set()
#: ``info["scenario"]`` entries that are not an effect's: the episode's draws and the state's own.
EPISODE_DRAWS = ("rate_multiplier", "strength_factor", "initial_vb", "noise_scale")
RESERVED_INFO = EPISODE_DRAWS + ("job", "flute_wear", "sensor_walk")


def _names(effect: Effect) -> set:
    """Every name ``effect`` puts in the tool draws and in ``info``."""
    return set(effect.tool_draws) | set(effect.tool_info(dict(effect.tool_draws))) | set(effect.pass_draws)


def register(effect: Effect, *, built_in: bool = False) -> Effect:
    """Add ``effect`` to the registry; returns it. Its name must be new, and so must every
    draw and ``info`` entry it declares. Register a plug-in where its module is imported, so
    that every process that unpickles a realism with it (Ray workers, async vector envs)
    has it too."""
    if not isinstance(effect, Effect) or not effect.name or not effect.name.isidentifier():
        raise ValueError(f"effect must be an Effect with an identifier as name, got {effect!r}")
    if effect.name in _REGISTRY:
        if _REGISTRY[effect.name] is effect:
            return effect
        raise ValueError(f"an effect named {effect.name!r} is already registered")
    taken = set(RESERVED_INFO) | {n for e in _REGISTRY.values() for n in _names(e)}
    clash = sorted(taken & _names(effect))
    if clash:
        raise ValueError(f"effect {effect.name!r} declares {clash}, names already used by another effect or the episode")
    _REGISTRY[effect.name] = effect
    if built_in:
        _BUILT_IN.add(effect.name)
    return effect


def unregister(name: str) -> None:
    """Remove the plug-in effect ``name`` (tests); the built-in effects stay."""
    if name in _BUILT_IN:
        raise ValueError(f"{name!r} is a built-in effect; only plug-ins can be unregistered")
    _REGISTRY.pop(name, None)


def registered() -> dict[str, Effect]:
    """The registered effects, in registration order."""
    return dict(_REGISTRY)


def get_effect(name: str) -> Effect:
    if name not in _REGISTRY:
        raise ValueError(f"no effect named {name!r}; registered: {list(_REGISTRY)}")
    return _REGISTRY[name]
