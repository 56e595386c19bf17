"""What a release holds (``DatasetSpec``): track, scenarios, tools, seeds, the split and the
signals; equal specs give byte-identical releases.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, fields

import numpy as np

from cnc_gym._util.validation import finite_scalar, flag, positive_int
from cnc_gym.datasets.release.schema import DEFAULT_TEST_FRACTION


@dataclass(frozen=True)
class DatasetSpec:
    """What a release holds; equal specs give byte-identical releases.

    track : realism of the lives (``cnc_gym.effects.realism``: "shop" or "clean")
    scenarios : scenario names (``cnc_gym.shop.scenarios``)
    tools : tool lives per scenario
    seed : base seed (tool k of scenario s is seeded from (seed, s, k))
    test_fraction : share of each scenario's tools in the test split (0 <= it < 1)
    signals : also write the per-pass sensed samples
    signal_rate : rate of the written samples [Hz] (None: the simulation's); the simulation's
        rate divided by an integer
    sample_rate : simulation rate [Hz] (None: the scenario's, 5 kHz)
    wear_scale : multiplies every wear rate (shorter lives for quick experiments; 1 = nominal)
    """

    track: str = "shop"
    scenarios: tuple = ("steel-slot",)
    tools: int = 100
    seed: int = 0
    test_fraction: float = DEFAULT_TEST_FRACTION
    signals: bool = False
    signal_rate: float | None = None
    sample_rate: float | None = None
    wear_scale: float = 1.0

    def __post_init__(self) -> None:
        from cnc_gym.effects.realism import get_realism
        from cnc_gym.shop.scenarios import get_scenario

        if isinstance(self.scenarios, str):
            object.__setattr__(self, "scenarios", tuple(s.strip() for s in self.scenarios.split(",") if s.strip()))
        if not isinstance(self.scenarios, (tuple, list)) or not self.scenarios:
            raise ValueError(f"scenarios must name one or more scenarios, got {self.scenarios!r}")
        object.__setattr__(self, "scenarios", tuple(self.scenarios))
        if len(set(self.scenarios)) != len(self.scenarios):
            raise ValueError(f"scenarios must be distinct, got {list(self.scenarios)}")
        for name in self.scenarios:
            get_scenario(name)
        if not isinstance(self.track, str):
            raise ValueError(f"track must be a realism name ('shop' or 'clean'), got {self.track!r}")
        get_realism(self.track)
        object.__setattr__(self, "tools", positive_int("tools", self.tools))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        fraction = finite_scalar("test_fraction", self.test_fraction, nonnegative=True)
        if fraction >= 1.0:
            raise ValueError(f"test_fraction must be in [0, 1), got {self.test_fraction!r}")
        object.__setattr__(self, "test_fraction", fraction)
        flag("signals", self.signals)
        object.__setattr__(self, "wear_scale", finite_scalar("wear_scale", self.wear_scale, positive=True))
        for name in ("signal_rate", "sample_rate"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, finite_scalar(name, getattr(self, name), positive=True))
        for sc in self.scenarios:
            self.decimation(sc)  # checks signal_rate against every scenario's rate

    def simulation_rate(self, scenario: str) -> float:
        from cnc_gym.shop.scenarios import get_scenario

        return self.sample_rate if self.sample_rate is not None else get_scenario(scenario).sample_rate

    def decimation(self, scenario: str) -> int:
        """Samples of the simulation per written signal sample."""
        rate = self.simulation_rate(scenario)
        if self.signal_rate is None:
            return 1
        m = rate / self.signal_rate
        if self.signal_rate > rate or abs(m - round(m)) > 1e-9:
            raise ValueError(f"signal_rate must be the simulation rate ({rate:g} Hz) divided by an integer, "
                             f"got {self.signal_rate!r}")
        return int(round(m))

    @property
    def train_tools(self) -> int:
        """Train lives per scenario (the first ones); the rest are test lives."""
        return self.tools - int(round(self.tools * self.test_fraction))

    def tool_id(self, scenario: str, k: int) -> int:
        return self.scenarios.index(scenario) * self.tools + k + 1

    def tool_seed(self, scenario: str, k: int) -> int:
        """The env seed of tool ``k`` of ``scenario``: a function of (seed, scenario, k) only."""
        return int(np.random.SeedSequence([self.seed, zlib.crc32(scenario.encode()), k]).generate_state(1)[0])

    def test_cut(self, scenario: str, k: int, last_pass: int) -> int:
        """The pass at which test tool ``k``'s life is cut: uniform in 1 .. T - 1 (1 if T = 1)."""
        if last_pass < 2:
            return 1
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, zlib.crc32(scenario.encode()), k, 1]))
        return int(rng.integers(1, last_pass))

    def pieces(self) -> list[tuple[str, int]]:
        """Every (scenario, k) of the release, in tool_id order."""
        return [(sc, k) for sc in self.scenarios for k in range(self.tools)]

    def as_dict(self) -> dict:
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v) for f in fields(self)}
