"""Supervised VB regressor: a small torch MLP from a pass's features to the flank wear VB.

The way most tool-wear papers work on real data (e.g. NASA milling, PHM 2010): recorded tool
lives with measured VB train a regressor; here the lives are simulated (``cnc_gym.agents.episodes``).

**Inputs.** The features of a pass (``cnc_gym.machine.features.DEFAULT_LAYOUT``, 28) (``CNCMill-v0``, ``obs_mode="features"``; see
``cnc_gym.envs``), post-pass rows only (``observations[t]``, t >= 1: row 0, the reset
observation, carries no signal). With ``history=h`` a row is the pass's features followed by
those of the h previous passes of the same tool, newest first (at the start of a life the first
post-pass row stands in for the passes before it); with ``first_pass=True`` the tool's first
post-pass row follows (the near-sharp tool's signals: a per-tool reference, as the EKF's T_0,
that separates wear from the material's and the sensors' tool-to-tool spread):
``28 (h + 1 + first_pass)`` inputs. Everything an input uses is observed online. Inputs are
standardised with the training rows' mean and standard deviation (float64); a feature that is
constant in the training set (std <= ``CONSTANT_REL_STD`` |mean|: the material id, commanded
speed, feed and depth of a one-scenario set) is ignored -- its scale is 0, so whatever value it
takes later it adds nothing. Standardised inputs are clipped at +-``INPUT_CLIP``.

**Target.** VB in micrometres (not VB / VB_limit: the signals grow with the wear land's width,
and a set may mix tools of different limits), standardised by the training mean and std. The
network has two outputs, the mean and the variance of VB (``var = softplus(raw) +
VAR_FLOOR`` in standardised units), trained with the beta-NLL loss (Seitzer et al., "On the
pitfalls of heteroscedastic uncertainty estimation with probabilistic neural networks", ICLR
2022): the Gaussian negative log-likelihood of each row weighted by its detached variance to
the power ``NLL_BETA`` -- stable, and the mean stays about as accurate as with a squared error.

**Variance calibration.** A network's variance fitted on its own training rows is too small
for new tools (on a dozen lives, 90 % intervals covered 10-25 % of held-out rows). With
``calibration_tools=k`` ``fit`` holds out k whole tool lives (drawn with ``seed``), trains a
network on the others, takes the factor that makes the held-out standardised squared
residuals average 1, then trains the final network on all lives (same seed) and applies that
factor to its variance (``variance_scale``; 1 with k = 0). The final network has seen more
data than the calibration one, so the factor errs on the wide side. Training costs twice.

**Training.** AdamW (``lr``, ``weight_decay``), mini-batches of ``batch_size`` rows shuffled by
a ``torch.Generator`` seeded ``seed`` (a batch at least the set's size: full batch), the
learning rate decayed by a cosine to ``LR_FINAL_FRACTION`` of ``lr``. Float32 on the CPU with
``TORCH_THREADS`` thread(s) (the caller's setting is restored); weights initialised under
``torch.manual_seed(seed)`` inside ``torch.random.fork_rng`` (the caller's global RNG is left
as it was): the same arguments give the same network. The defaults train ~10k rows in a few
seconds.

**Estimator** (``SupervisedEstimator``, the baselines' interface): ``update`` predicts VB for
the pass; ``estimate`` reports VB clipped at >= 0, SOH = 1 - VB / ``context.vb_limit`` (not
clipped below 0, like the baselines), ``soh_std`` = the calibrated VB std / VB_limit. The RUL
comes from the trend of the last ``RUL_WINDOW`` VB estimates against the cumulative cut time
(feature ``CUT_TIME_FEATURE``): least-squares slope s, ``rul_seconds = max(VB_limit - VB, 0) /
s``, ``rul_passes = rul_seconds`` / the mean cut time per pass over the window. Undefined
(``nan``) with fewer than ``RUL_MIN_POINTS`` estimates or no cut-time spread; ``inf`` when the
trend is not increasing. Before the first pass: the training set's mean and std of a new
tool's VB (``vb[0]``), RUL ``nan``.

**Saved** (``save``/``load``) as one ``torch.save`` file of plain types and tensors (format
``SAVE_FORMAT``, version ``SAVE_VERSION``): hyperparameters, the network's ``state_dict``, the
input mean and inverse scale (float64), the target mean and std [um], the variance scale and
the new-tool VB's mean and std [m]; written atomically (temporary file in the same folder, then ``os.replace``),
read with ``torch.load(weights_only=True)`` (no code runs). A loaded estimator predicts exactly
what the saved one did.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from cnc_gym.agents._torch import torch_threads
from cnc_gym.agents.baselines import CUT_TIME_FEATURE, Estimate, EstimatorContext
from cnc_gym.machine.features import DEFAULT_LAYOUT
from cnc_gym.agents.episodes import ToolLife, ToolSet
from cnc_gym._util.atomic import atomic_write
from cnc_gym._util.validation import finite_scalar, positive_int

#: Features of one pass (CNCMill-v0's feature observation).
N_FEATURES = DEFAULT_LAYOUT.size
#: VB unit of the regression target: micrometres.
UM = 1e-6
#: A training feature with std <= CONSTANT_REL_STD |mean| (or std 0) is constant: ignored.
CONSTANT_REL_STD = 1e-6
#: Standardised inputs are clipped to +-INPUT_CLIP (out-of-range passes stay bounded).
INPUT_CLIP = 10.0
#: Variance floor of the network's head, in standardised target units (std 1 % of VB's).
VAR_FLOOR = 1e-4
#: beta of the beta-NLL loss (0: plain Gaussian NLL; 1: the mean's gradient of a squared error).
NLL_BETA = 0.5
#: The cosine schedule ends at this fraction of the initial learning rate.
LR_FINAL_FRACTION = 0.05
#: RUL: trend over the last RUL_WINDOW VB estimates; at least RUL_MIN_POINTS of them.
RUL_WINDOW = 5
RUL_MIN_POINTS = 2
#: Network and training precision.
DTYPE = torch.float32
#: Default hyperparameters of ``fit``.
DEFAULT_EPOCHS = 100
DEFAULT_HIDDEN = (64, 64)
DEFAULT_LR = 3e-3
DEFAULT_WEIGHT_DECAY = 1e-4
DEFAULT_BATCH_SIZE = 128
#: torch threads while training and predicting: a network this small gains nothing from more,
#: and on a busy machine two threads ran 10-30x slower than one; results then do not depend
#: on the machine's thread count.
TORCH_THREADS = 1
#: Identification of the saved file.
SAVE_FORMAT = "cnc-gym-supervised-vb"
SAVE_VERSION = 1


# --------------------------------------------------------------------------- data



def _check_observations(name: str, observations, width: int = N_FEATURES) -> np.ndarray:
    """(n, width) finite float64 array, or ValueError naming ``name``, its shape or values."""
    arr = np.asarray(observations, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] == 0:
        raise ValueError(f"{name} must have shape (n >= 1, {width}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr).all(axis=1)).tolist()
        raise ValueError(f"{name} must be finite, got NaN or inf in rows {bad}")
    return arr


def build_inputs(observations: np.ndarray, history: int, first_pass: bool) -> np.ndarray:
    """One tool's consecutive post-pass rows (n, 28) -> network inputs (n, 28 (history + 1 +
    first_pass)): each row, its ``history`` predecessors newest first (row 0 stands in before
    the start), then, with ``first_pass``, row 0 itself (the tool's first pass)."""
    n = observations.shape[0]
    blocks = [observations[np.maximum(np.arange(n) - k, 0)] for k in range(history + 1)]
    if first_pass:
        blocks.append(np.repeat(observations[:1], n, axis=0))
    return np.concatenate(blocks, axis=1)


def _tool_rows(tool: ToolLife, history: int, first_pass: bool) -> tuple[np.ndarray, np.ndarray]:
    """Inputs and VB [m] of a tool's post-pass rows (t >= 1)."""
    obs = np.asarray(tool.observations, dtype=float)
    vb = np.asarray(tool.vb, dtype=float)
    if obs.ndim != 2 or obs.shape[1] != N_FEATURES:
        raise ValueError(f"tool observations must have shape (T + 1, {N_FEATURES}), got {obs.shape}")
    if vb.shape != (obs.shape[0],):
        raise ValueError(f"tool vb must have shape ({obs.shape[0]},) like its observations, got {vb.shape}")
    if not (np.all(np.isfinite(obs)) and np.all(np.isfinite(vb))):
        raise ValueError("tool observations and vb must be finite, got NaN or inf")
    return build_inputs(obs[1:], history, first_pass), vb[1:]


def _tool_list(tools) -> list[ToolLife]:
    if not isinstance(tools, (ToolSet, Sequence)):
        raise TypeError(f"tools must be a ToolSet or a sequence of ToolLife, got {type(tools).__name__}")
    tools = list(tools)
    if not tools:
        raise ValueError("tools must hold at least one tool life, got 0")
    return tools


def _stack_tools(tools: list[ToolLife], history: int, first_pass: bool) -> tuple[np.ndarray, np.ndarray]:
    rows = [_tool_rows(t, history, first_pass) for t in tools]  # ToolLife holds >= 1 pass
    return np.concatenate([x for x, _ in rows]), np.concatenate([y for _, y in rows])


@dataclass(frozen=True)
class Standardiser:
    """x -> clip((x - mean) inv_scale, +-INPUT_CLIP); inv_scale 0 for constant features."""

    mean: np.ndarray
    inv_scale: np.ndarray

    @classmethod
    def from_rows(cls, x: np.ndarray) -> "Standardiser":
        mean, std = x.mean(axis=0), x.std(axis=0)
        constant = (std == 0) | (std <= CONSTANT_REL_STD * np.abs(mean))
        return cls(mean, np.where(constant, 0.0, 1.0 / np.where(constant, 1.0, std)))

    def __call__(self, x: np.ndarray) -> torch.Tensor:
        z = np.clip((x - self.mean) * self.inv_scale, -INPUT_CLIP, INPUT_CLIP)
        return torch.as_tensor(z, dtype=DTYPE)


# --------------------------------------------------------------------------- network

class VBNetwork(nn.Module):
    """MLP (SiLU) with two outputs: the standardised VB mean and its variance (> VAR_FLOOR)."""

    def __init__(self, n_inputs: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = n_inputs
        for h in hidden:
            layers += [nn.Linear(width, h), nn.SiLU()]
            width = h
        layers.append(nn.Linear(width, 2))
        self.body = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        out = self.body(x)
        return out[:, 0], nn.functional.softplus(out[:, 1]) + VAR_FLOOR


def beta_nll(mean: torch.Tensor, var: torch.Tensor, target: torch.Tensor, beta: float = NLL_BETA) -> torch.Tensor:
    """Mean beta-NLL: (log var + (y - mean)^2 / var) / 2, each row weighted by var^beta (detached)."""
    nll = 0.5 * (torch.log(var) + (target - mean) ** 2 / var)
    return (nll * var.detach() ** beta).mean()


def _train(net: VBNetwork, x: torch.Tensor, y: torch.Tensor, config: "FitConfig",
           generator: torch.Generator) -> None:
    """AdamW on the beta-NLL, shuffled mini-batches, cosine learning-rate decay."""
    n = x.shape[0]
    batch = min(config.batch_size, n)
    steps_per_epoch = math.ceil(n / batch)
    optimiser = torch.optim.AdamW(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, config.epochs * steps_per_epoch,
                                                          eta_min=config.lr * LR_FINAL_FRACTION)
    net.train()
    for _ in range(config.epochs):
        order = torch.randperm(n, generator=generator) if batch < n else torch.arange(n)
        for k in range(steps_per_epoch):
            idx = order[k * batch : (k + 1) * batch]
            mean, var = net(x[idx])
            loss = beta_nll(mean, var, y[idx])
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            schedule.step()
    net.eval()


# --------------------------------------------------------------------------- fit

@dataclass(frozen=True)
class FitConfig:
    """The checked hyperparameters of ``fit`` (saved with the network)."""

    seed: int
    epochs: int
    hidden: tuple[int, ...]
    lr: float
    weight_decay: float
    history: int
    first_pass: bool
    batch_size: int
    calibration_tools: int

    @property
    def n_inputs(self) -> int:
        return N_FEATURES * (self.history + 1 + int(self.first_pass))

    def to_dict(self) -> dict:
        """Plain types (``torch.load(weights_only=True)`` reads them back)."""
        return {"seed": self.seed, "epochs": self.epochs, "hidden": list(self.hidden), "lr": self.lr,
                "weight_decay": self.weight_decay, "history": self.history, "first_pass": self.first_pass,
                "batch_size": self.batch_size, "calibration_tools": self.calibration_tools}

    @classmethod
    def from_dict(cls, d: dict) -> "FitConfig":
        return cls(int(d["seed"]), int(d["epochs"]), tuple(int(h) for h in d["hidden"]), float(d["lr"]),
                   float(d["weight_decay"]), int(d["history"]), bool(d["first_pass"]), int(d["batch_size"]),
                   int(d["calibration_tools"]))


def _nonnegative_int(name: str, value) -> int:
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value == 0:
        return 0
    try:
        return positive_int(name, value)
    except ValueError:
        raise ValueError(f"{name} must be a non-negative integer, got {value!r}") from None


def _check_hidden(hidden) -> tuple[int, ...]:
    message = f"hidden must be a non-empty sequence of positive integers, got {hidden!r}"
    if isinstance(hidden, (str, bytes)):
        raise ValueError(message)
    try:
        sizes = tuple(hidden)
    except TypeError:
        raise ValueError(message) from None
    if not sizes:
        raise ValueError(message)
    try:
        return tuple(positive_int("hidden", h) for h in sizes)
    except ValueError:
        raise ValueError(message) from None


def _check_flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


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
    """Train a VB regressor on recorded tool lives (see the module docstring).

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


# --------------------------------------------------------------------------- estimator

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
        """Write atomically (temporary file in the same folder, then rename); see the module docstring."""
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
