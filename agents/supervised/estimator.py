"""``fit`` (training, with the held-out variance calibration) and the trained regressor
``SupervisedEstimator`` (the baselines' interface, the RUL from the VB trend, save and load);
one module, as each makes the other.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from cnc_gym._util.atomic import atomic_write
from cnc_gym._util.validation import finite_scalar, positive_int
from cnc_gym.agents._torch import torch_threads
from cnc_gym.agents.baselines import CUT_TIME_FEATURE, Estimate, EstimatorContext
from cnc_gym.agents.episodes import ToolLife, ToolSet
from cnc_gym.agents.supervised.config import (
    DEFAULT_BATCH_SIZE,
    DEFAULT_EPOCHS,
    DEFAULT_HIDDEN,
    DEFAULT_LR,
    DEFAULT_WEIGHT_DECAY,
    FitConfig,
    _check_flag,
    _check_hidden,
    _nonnegative_int,
)
from cnc_gym.agents.supervised.data import (
    DTYPE,
    UM,
    Standardiser,
    _check_observations,
    _stack_tools,
    _tool_list,
    build_inputs,
)
from cnc_gym.agents.supervised.network import VBNetwork, _train
from cnc_gym.machine.features import DEFAULT_LAYOUT

#: RUL: trend over the last RUL_WINDOW VB estimates; at least RUL_MIN_POINTS of them.
RUL_WINDOW = 5
RUL_MIN_POINTS = 2


#: torch threads while training and predicting: a network this small gains nothing from more,
#: and on a busy machine two threads ran 10-30x slower than one; results then do not depend
#: on the machine's thread count.
TORCH_THREADS = 1
#: Identification of the saved file.
SAVE_FORMAT = "cnc-gym-supervised-vb"
SAVE_VERSION = 1


def _split_tools(tools: list[ToolLife], calibration_tools: int, seed: int) -> tuple[list[ToolLife], list[ToolLife]]:
    """(training, calibration): ``calibration_tools`` lives with passes, drawn with ``seed``."""
    usable = [k for k, t in enumerate(tools) if t.passes > 0]
    if calibration_tools >= len(usable):
        raise ValueError(f"calibration_tools must leave at least one tool life with passes to train on, got "
                         f"{calibration_tools} of {len(usable)} such lives")
    order = torch.randperm(len(usable), generator=torch.Generator().manual_seed(seed)).tolist()
    held = {usable[k] for k in order[:calibration_tools]}
    return [t for k, t in enumerate(tools) if k not in held], [tools[k] for k in sorted(held)]


def _train_estimator(tools: list[ToolLife], config: FitConfig) -> "SupervisedEstimator":
    """Standardise, initialise (seeded) and train on ``tools``; variance scale 1."""
    x, vb = _stack_tools(tools, config.history, config.first_pass)
    standardiser = Standardiser.from_rows(x)
    vb_um = vb / UM
    target_mean, target_std = float(vb_um.mean()), float(vb_um.std())
    target_std = target_std if target_std > 0 else 1.0
    y = torch.as_tensor((vb_um - target_mean) / target_std, dtype=DTYPE)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.seed)
        net = VBNetwork(config.n_inputs, config.hidden).to(DTYPE)
    generator = torch.Generator().manual_seed(config.seed)
    _train(net, standardiser(x), y, config, generator)
    new_vb = np.array([float(t.vb[0]) for t in tools])
    return SupervisedEstimator(net, standardiser, target_mean, target_std, 1.0, float(new_vb.mean()),
                               float(new_vb.std()), config)


def _variance_scale(est: "SupervisedEstimator", tools: list[ToolLife]) -> float:
    """Factor on the variance making the standardised squared residuals of ``tools`` average 1."""
    z2 = []
    for t in tools:
        mean, std = est.predict(t.observations[1:], clip=False)
        z2.append(((np.asarray(t.vb[1:], dtype=float) - mean) / std) ** 2)
    return float(np.mean(np.concatenate(z2)))


def fit(tools: ToolSet | Sequence[ToolLife], seed: int = 0, epochs: int = DEFAULT_EPOCHS,
        hidden: Sequence[int] = DEFAULT_HIDDEN, lr: float = DEFAULT_LR, weight_decay: float = DEFAULT_WEIGHT_DECAY,
        history: int = 0, first_pass: bool = False, batch_size: int = DEFAULT_BATCH_SIZE,
        calibration_tools: int = 0) -> "SupervisedEstimator":
    """Train a VB regressor on recorded tool lives (see the package docstring).

    ``history``: previous passes in each input row; ``first_pass``: the tool's first pass in
    each input row; ``calibration_tools``: whole lives held out to calibrate the variance, after
    which the network is trained again on all lives (0: the variance as trained).
    """
    tools = _tool_list(tools)
    config = FitConfig(_nonnegative_int("seed", seed), positive_int("epochs", epochs), _check_hidden(hidden),
                       finite_scalar("lr", lr, positive=True),
                       finite_scalar("weight_decay", weight_decay, nonnegative=True),
                       _nonnegative_int("history", history), _check_flag("first_pass", first_pass),
                       positive_int("batch_size", batch_size), _nonnegative_int("calibration_tools", calibration_tools))
    scale = 1.0
    with torch_threads(TORCH_THREADS):
        if config.calibration_tools:
            train, held = _split_tools(tools, config.calibration_tools, config.seed)
            scale = _variance_scale(_train_estimator(train, config), held)
        est = _train_estimator(tools, config)
    est.variance_scale = scale
    return est


class SupervisedEstimator:
    """A trained VB regressor with the baselines' interface (reset / update / estimate).

    Made by ``fit`` or ``load``; ``predict`` / ``predict_vb`` for batches of one tool's passes.
    """

    def __init__(self, network: VBNetwork, standardiser: Standardiser, target_mean_um: float, target_std_um: float,
                 variance_scale: float, new_tool_vb: float, new_tool_vb_std: float, config: FitConfig) -> None:
        self.network = network.eval()
        self.standardiser = standardiser
        self.target_mean_um = float(target_mean_um)
        self.target_std_um = float(target_std_um)
        self.variance_scale = float(variance_scale)
        self.new_tool_vb = float(new_tool_vb)
        self.new_tool_vb_std = float(new_tool_vb_std)
        self.config = config
        self.context: EstimatorContext | None = None
        self._first: np.ndarray | None = None
        self._recent: deque[np.ndarray] = deque(maxlen=config.history + 1)
        self._vb: deque[float] = deque(maxlen=RUL_WINDOW)
        self._time: deque[float] = deque(maxlen=RUL_WINDOW)
        self._std = float("nan")

    # ------------------------------------------------------------------ batched prediction
    def _predict_inputs(self, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unclipped VB mean and std [m] of network input rows (n, ``config.n_inputs``)."""
        with torch.no_grad(), torch_threads(TORCH_THREADS):
            mean, var = self.network(self.standardiser(inputs))
        mean_um = mean.double().numpy() * self.target_std_um + self.target_mean_um
        std_um = np.sqrt(var.double().numpy() * self.variance_scale) * self.target_std_um
        return mean_um * UM, std_um * UM

    def predict(self, observations, clip: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """VB mean (clipped at >= 0 unless ``clip=False``) and std [m], each (n,), of one tool's
        consecutive post-pass observations (n, 28), its first pass first (with ``history`` or
        ``first_pass``, row k is read as pass k + 1 of the tool)."""
        obs = _check_observations("observations", observations)
        mean, std = self._predict_inputs(build_inputs(obs, self.config.history, self.config.first_pass))
        return (np.maximum(mean, 0.0) if clip else mean), std

    def predict_vb(self, observations) -> np.ndarray:
        """VB [m] (n,), clipped at >= 0, of one tool's consecutive post-pass observations (n, 28)."""
        return self.predict(observations)[0]

    # ------------------------------------------------------------------ interface
    @classmethod
    def untrained(cls, **fit_kwargs) -> "SupervisedEstimator":
        """An estimator to be trained by ``fit(training_lives, context)`` (the benchmark's
        ``Trainable``) with ``fit_kwargs`` of the module-level ``fit`` (its ``seed`` comes
        from the context)."""
        est = cls.__new__(cls)
        est._fit_kwargs = dict(fit_kwargs)
        est.network, est.context = None, None
        return est

    def fit(self, training_lives, context) -> None:
        """Train (again) on ``training_lives`` (a ``ToolSet``) with seed ``context.seed``
        (``cnc_gym.agents.protocols.FitContext``) and this estimator's fit arguments."""
        kwargs = dict(getattr(self, "_fit_kwargs", {}))
        trained = fit(training_lives, seed=int(context.seed), **kwargs)
        self.__dict__.update(trained.__dict__)
        self._fit_kwargs = kwargs

    def reset(self, context: EstimatorContext, first_observation=None) -> None:
        if getattr(self, "network", None) is None:
            raise RuntimeError("this SupervisedEstimator is untrained: call fit(training_lives, context) first")
        # trained on the default layout's features: read them by name from the context's layout
        self._columns = (None if context.layout == DEFAULT_LAYOUT
                         else context.require(DEFAULT_LAYOUT.names, "SupervisedEstimator"))
        self._width = context.layout.size
        self.context = context
        self._first = None
        self._recent.clear()
        self._vb.clear()
        self._time.clear()
        self._std = float("nan")

    def update(self, observation) -> None:
        if self.context is None:
            raise RuntimeError("call reset(context) before update()")
        obs = np.asarray(observation, dtype=float)
        if obs.shape != (self._width,):
            raise ValueError(f"observation must have the context layout's {self._width} features, got shape {obs.shape}")
        if self._columns is not None:
            obs = obs[self._columns]
        obs = _check_observations("observation", obs[None])[0]
        if self._first is None:
            self._first = obs
            self._recent.extend([obs] * (self.config.history + 1))
        else:
            self._recent.appendleft(obs)
        blocks = list(self._recent) + ([self._first] if self.config.first_pass else [])
        mean, std = self._predict_inputs(np.concatenate(blocks)[None])
        self._vb.append(max(float(mean[0]), 0.0))
        self._time.append(float(obs[CUT_TIME_FEATURE]))
        self._std = float(std[0])

    def estimate(self) -> Estimate:
        c = self.context
        if c is None:
            raise RuntimeError("call reset(context) before estimate()")
        if not self._vb:  # a new tool: the training set's new-tool wear
            vb = self.new_tool_vb
            return Estimate(1.0 - vb / c.vb_limit, self.new_tool_vb_std / c.vb_limit, vb, float("nan"), float("nan"))
        vb = self._vb[-1]
        rul_seconds, rul_passes = self._rul(vb, c.vb_limit)
        return Estimate(1.0 - vb / c.vb_limit, self._std / c.vb_limit, vb, rul_passes, rul_seconds)

    def _rul(self, vb: float, vb_limit: float) -> tuple[float, float]:
        """(seconds, passes) to VB_limit by the least-squares VB trend against cut time."""
        vbs, times = np.array(self._vb), np.array(self._time)
        if vbs.size < RUL_MIN_POINTS or np.ptp(times) <= 0:
            return float("nan"), float("nan")
        dt = times - times.mean()
        slope = float(dt @ (vbs - vbs.mean()) / (dt @ dt))
        if slope <= 0:
            return float("inf"), float("inf")
        seconds = max(vb_limit - vb, 0.0) / slope
        pass_time = float(np.mean(np.diff(times)))
        return seconds, (seconds / pass_time if pass_time > 0 else float("nan"))

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> Path:
        """Write atomically (temporary file in the same folder, then rename); see the package docstring."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        payload = {"format": SAVE_FORMAT, "version": SAVE_VERSION, "config": self.config.to_dict(),
                   "state_dict": self.network.state_dict(),
                   "input_mean": torch.from_numpy(np.asarray(self.standardiser.mean, dtype=np.float64)),
                   "input_inv_scale": torch.from_numpy(np.asarray(self.standardiser.inv_scale, dtype=np.float64)),
                   "target_mean_um": self.target_mean_um, "target_std_um": self.target_std_um,
                   "variance_scale": self.variance_scale, "new_tool_vb": self.new_tool_vb,
                   "new_tool_vb_std": self.new_tool_vb_std}
        atomic_write(path, lambda handle: torch.save(payload, handle))
        return path

    @classmethod
    def load(cls, path: str | Path) -> "SupervisedEstimator":
        """Read a file written by ``save`` (``torch.load(weights_only=True)``: no code runs)."""
        data = torch.load(Path(path), weights_only=True, map_location="cpu")
        if not isinstance(data, dict) or data.get("format") != SAVE_FORMAT:
            raise ValueError(f"{path} is not a saved SupervisedEstimator (format {SAVE_FORMAT!r})")
        if data.get("version") != SAVE_VERSION:
            raise ValueError(f"{path}: version must be {SAVE_VERSION}, got {data.get('version')!r}")
        config = FitConfig.from_dict(data["config"])
        net = VBNetwork(config.n_inputs, config.hidden).to(DTYPE)
        net.load_state_dict(data["state_dict"])
        standardiser = Standardiser(data["input_mean"].numpy(), data["input_inv_scale"].numpy())
        return cls(net, standardiser, data["target_mean_um"], data["target_std_um"], data["variance_scale"],
                   data["new_tool_vb"], data["new_tool_vb_std"], config)
