"""The SOH benchmark's configuration: its methods, policies and references, the tracks
(``TrackSpec``, ``TRACKS``) and the run's sizes (``BenchmarkConfig``, ``QUICK``); the
benchmark's documentation is ``cnc_gym.benchmarks.soh``'s docstring.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cnc_gym.benchmarks import soh_methods, soh_report
from cnc_gym.benchmarks._io import FIGURES_DIR
from cnc_gym.benchmarks.soh_tracks import (MAX_SEEDS, SEED_STRIDE)
from cnc_gym.effects.realism import get_realism
from cnc_gym.shop.scenarios import get_scenario


#: Shift seeds of benchmark seed k are base + 100 k + j, j < shifts: at most this many shifts.
MAX_SHIFTS = 100


#: The robustness profile's factor on one nuisance's spread.
ROBUSTNESS_FACTOR = soh_report.ROBUSTNESS_FACTOR


#: The shipped estimators and maintenance policies (``soh_methods.BUILTIN``), in the results' order.
METHODS = tuple(soh_methods.BUILTIN_ESTIMATORS)


RL_POLICIES = tuple(soh_methods.BUILTIN_POLICIES)


REFERENCES = soh_methods.REFERENCES


FIGURES = FIGURES_DIR


#: Where a run that is not the published one writes by default.
USER_OUT = Path("cnc-gym-benchmark")


@dataclass(frozen=True)
class TrackSpec:
    """One track: its physics (``realism``), training and held-out scenarios, and whether
    it reports the robustness profile."""

    name: str
    realism: str
    train_scenarios: tuple[str, ...]
    held_out_scenarios: tuple[str, ...]
    robustness: bool = False

    def __post_init__(self) -> None:
        get_realism(self.realism)  # KeyError listing the valid names
        for sc in self.train_scenarios + self.held_out_scenarios:
            get_scenario(sc)
        if not self.train_scenarios:
            raise ValueError(f"track {self.name!r}: train_scenarios must name at least one scenario, got none")
        overlap = set(self.train_scenarios) & set(self.held_out_scenarios)
        if overlap:
            raise ValueError(f"track {self.name!r}: held_out_scenarios must not be training scenarios, "
                             f"got {sorted(overlap)} in both")

    @property
    def test_scenarios(self) -> tuple[str, ...]:
        return tuple(self.train_scenarios) + tuple(self.held_out_scenarios)


TRACKS = (
    TrackSpec("clean", "clean", ("steel-slot", "nasa-cast-iron"), ("nasa-steel",)),
    TrackSpec("shop", "shop", ("steel-slot", "nasa-cast-iron", "job-shop"), ("nasa-steel",), robustness=True),
)


@dataclass(frozen=True)
class BenchmarkConfig:
    """Sizes and methods of the benchmark (the defaults are the published run).

    ``methods``: names of estimators and policies (shipped, entry points or ``plugins``; the
    references always run besides them); ``plugins``: (name, ``"package.module:factory"``)
    pairs, ``--method``'s."""

    seeds: int = 5
    train_tools: int = 6  # per training scenario
    test_tools: int = 1  # per seed and test scenario
    shifts: int = 4  # maintenance shifts per seed and test scenario
    shift_passes: int = 600
    supervised_epochs: int = 100
    supervised_calibration_tools: int = 3  # whole training lives held out to calibrate its variance
    robustness_tools: int = 2  # per nuisance
    robustness_scenario: str = "steel-slot"
    methods: tuple[str, ...] = METHODS + RL_POLICIES
    plugins: tuple[tuple[str, str], ...] = ()
    tracks: tuple[TrackSpec, ...] = TRACKS
    time_budget: float | None = None  # s: seeds whose training did not start within it are skipped (reported)
    cache: str | None = None  # folder for recorded tool lives (reused when present)

    def __post_init__(self) -> None:
        for name in ("seeds", "train_tools", "test_tools", "shifts", "shift_passes", "supervised_epochs",
                     "robustness_tools"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if self.shifts > MAX_SHIFTS:
            raise ValueError(f"shifts must be at most {MAX_SHIFTS} (the seed layout), got {self.shifts!r}")
        if self.seeds > MAX_SEEDS:
            raise ValueError(f"seeds must be at most {MAX_SEEDS} (the seed layout), got {self.seeds!r}")
        if self.test_tools > SEED_STRIDE:
            raise ValueError(f"test_tools must be at most {SEED_STRIDE} (the seed layout), got {self.test_tools!r}")
        plugins = tuple(tuple(p) for p in self.plugins)
        for p in plugins:
            if len(p) != 2 or soh_methods.parse(f"{p[0]}={p[1]}") != p:
                raise ValueError(f"plugins must be (name, 'package.module:factory') pairs, got {p!r}")
        object.__setattr__(self, "plugins", plugins)
        known = self.known_methods()
        unknown = [m for m in self.methods if m not in known]
        if unknown:
            raise ValueError(f"methods must be among {', '.join(known)} (or given as plugins); got {unknown}")
        if len(set(self.methods)) != len(self.methods):
            raise ValueError(f"methods must be distinct, got {list(self.methods)}")
        if not self.tracks or not all(isinstance(t, TrackSpec) for t in self.tracks):
            raise ValueError(f"tracks must be one or more TrackSpec, got {self.tracks!r}")
        if len({t.name for t in self.tracks}) != len(self.tracks):
            raise ValueError(f"tracks must have distinct names, got {[t.name for t in self.tracks]}")
        get_scenario(self.robustness_scenario)
        if self.time_budget is not None and not (np.isfinite(self.time_budget) and self.time_budget > 0):
            raise ValueError(f"time_budget must be a positive number of seconds, got {self.time_budget!r}")

    def known_methods(self) -> dict:
        """{name: factory} of every method this configuration can name (``soh_methods.factories``)."""
        return soh_methods.factories(self.plugins, self.supervised_epochs, self.supervised_calibration_tools)

    @property
    def run_methods(self) -> tuple[str, ...]:
        """The methods that run: the references, then ``methods`` in order."""
        return tuple(dict.fromkeys(REFERENCES + tuple(self.methods)))


QUICK = BenchmarkConfig(seeds=2, train_tools=2, test_tools=1, shifts=1, shift_passes=200,
                        supervised_epochs=30, supervised_calibration_tools=1,
                        robustness_tools=1, robustness_scenario="nasa-steel")
