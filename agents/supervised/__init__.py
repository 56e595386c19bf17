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

Modules: ``data`` (input rows and their standardiser), ``config`` (the hyperparameters),
``network`` (the MLP, its loss and training loop) and ``estimator`` (``fit`` and
``SupervisedEstimator``). Before cnc-gym 0.4 this package was the module
``cnc_gym.agents.supervised``.
"""

from cnc_gym.agents.supervised.config import (
    DEFAULT_BATCH_SIZE,
    DEFAULT_EPOCHS,
    DEFAULT_HIDDEN,
    DEFAULT_LR,
    DEFAULT_WEIGHT_DECAY,
    FitConfig,
)
from cnc_gym.agents.supervised.data import (
    CONSTANT_REL_STD,
    DTYPE,
    INPUT_CLIP,
    N_FEATURES,
    UM,
    Standardiser,
    build_inputs,
)
from cnc_gym.agents.supervised.estimator import (
    RUL_MIN_POINTS,
    RUL_WINDOW,
    SAVE_FORMAT,
    SAVE_VERSION,
    TORCH_THREADS,
    SupervisedEstimator,
    fit,
)
from cnc_gym.agents.supervised.network import (
    LR_FINAL_FRACTION,
    NLL_BETA,
    VAR_FLOOR,
    VBNetwork,
    beta_nll,
)

__all__ = [
    "N_FEATURES", "UM", "CONSTANT_REL_STD", "INPUT_CLIP", "DTYPE", "build_inputs",
    "Standardiser", "DEFAULT_EPOCHS", "DEFAULT_HIDDEN", "DEFAULT_LR", "DEFAULT_WEIGHT_DECAY",
    "DEFAULT_BATCH_SIZE", "FitConfig", "VAR_FLOOR", "NLL_BETA", "LR_FINAL_FRACTION",
    "VBNetwork", "beta_nll", "RUL_WINDOW", "RUL_MIN_POINTS", "TORCH_THREADS", "SAVE_FORMAT",
    "SAVE_VERSION", "fit", "SupervisedEstimator",
]
