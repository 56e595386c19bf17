"""Gymnasium environments of cnc-gym: tool state-of-health estimation and tool maintenance.

``CNCMillingEnv`` (``gym.make("CNCMill-v0")``)
    An episode is one tool's life: a new tool (small random initial wear) cuts one part per
    step, pass after pass, at full physics resolution (every sample at the scenario's rate,
    5 kHz by default). The tool wear is hidden; the agent sees what a machine's controller
    sees.

    **Observation** (``obs_mode="features"``, float32 Box of shape (28,) with the default
    channels, finite bounds): the feature vector of ``cnc_gym.machine.features`` (one layout for the
    env, the agents, the demo and the docs; ``env.unwrapped.feature_layout`` names every
    entry):

    | index | feature | unit |
    |---|---|---|
    | 0-4 | spindle torque while the tool is engaged: mean, std, RMS, peak abs, energy at the tooth-passing frequency | N m, N m, N m, N m, (N m)^2 |
    | 5-9 | spindle speed, the same five | rad/s, ..., (rad/s)^2 |
    | 10-14 | motor current, the same five | A, ..., A^2 |
    | 15 | commanded spindle speed | rad/s |
    | 16 | commanded feed of the cutting moves | m/s |
    | 17 | programmed depth of cut | m |
    | 18 | material id (``scenarios.MATERIAL_IDS``) | - |
    | 19 | cumulative engaged cutting time of this tool | s |
    | 20-25 | per channel: mean while not engaged (air cut, approach, exit), energy at the spindle frequency (1 x rev) | N m, (N m)^2, rad/s, ..., A^2 |
    | 26 | programmed radial depth of cut a_e (the tool diameter in a slot) | m |
    | 27 | path kind (``features.PATH_IDS``) | - |

    Entries 0-19 are those of cnc-gym 0.1. With ``channels=(...)`` every selected channel
    has its five statistics (in the order given), then entries 15-19's conditions, then the
    per-channel extras and the part's conditions. The energy at a frequency f is the squared
    amplitude of that DFT component. ``obs_mode="signals"``: a (C, window) float32 array --
    the channels while engaged, resampled to ``window`` points.

    **Action** Box(-1, 1, (1,)): the agent's SOH estimate, SOH_est = (a + 1) / 2.

    **Reward** -|SOH_est - SOH_true|, SOH_true = clip(1 - VB / VB_limit, 0, 1): in [-1, 0].

    **Termination** when VB reaches the tool's VB_limit (end of life); **truncation** at the
    scenario's pass budget (the registered ``max_episode_steps`` is a safety cap above it). The
    observation bounds are those of the scenario's machine and realism (a worst-case tool on
    it, see ``observation_bounds``); ``reset(options={"scenario": ...})`` switches among the
    scenarios named at construction (``scenarios=(...)``; the space is the union of theirs).

    **Realism** ``realism="shop"`` (default): every built-in shop-floor effect of
    ``cnc_gym.effects`` (one module each; a plug-in joins with ``Realism.with_effect``) -- runout, tool-to-tool edge coefficients, material batches, spindle
    warm-up, sensor gain / offset / drift / outliers / drops, wear-curve shape, chipping --
    at its default spread; ``"clean"``: none of them (cnc-gym 0.1's episodes). The tool's VB
    is its most worn flute's.

    **info** (ground truth the agent must not see): ``vb`` [m], ``soh``, ``beta`` (mean in-cut
    equivalent spindle friction, N m s/rad), ``tool_life_used`` [%], ``pass_index``,
    ``cutting_time`` [s of real contact], ``scenario`` (its parameters, the realism's switches,
    the episode's draws and the current part's: strength, spindle warm-up, chips, per-flute
    wear, sensor walk), and with ``record_signals=True`` the pass's per-sample ``signals``.

``CNCMillMaintenanceEnv`` (``gym.make("CNCMillMaintenance-v0")``)
    The same machine; Discrete(2): 0 = continue, 1 = replace the tool before the next pass.
    A shift of ``shift_passes`` passes across as many tools as needed; see the class.

``CNCMillingVectorEnv`` and ``CNCMillMaintenanceVectorEnv`` (``gym.make_vec(...,
vectorization_mode="vector_entry_point")``)
    The native vector envs of the two tasks: all sub-envs through one batched simulator,
    sub-env i seeded ``seed + i`` exactly the single env seeded ``seed + i`` (the single and
    the vector env of a task run the same rule object). Gymnasium's ``autoreset_mode``
    ``NEXT_STEP`` (default) or ``SAME_STEP``; ``render_mode="rgb_array"``: a tuple of the
    sub-envs' frames.

The package's modules: ``bounds`` (observation modes and bounds), ``core`` (the episode core
both env kinds share), ``rules`` (the tasks' rules), ``milling`` (the single envs), ``vector``
(the native vector envs). Before cnc-gym 0.4 all of it was the module ``cnc_gym.env``.
"""

from cnc_gym.envs.bounds import BOUND_MARGIN, DEFAULT_WINDOW, N_FEATURES, OBS_MODES, pass_signals, union_bounds
from cnc_gym.envs.core import default_workers, observation_bounds
from cnc_gym.envs.milling import CNCMillingEnv, CNCMillMaintenanceEnv
from cnc_gym.envs.rules import DEFAULT_COSTS, MaintenanceCosts, estimation_reward, soh_from_action
from cnc_gym.envs.vector import AUTORESET_MODES, PER_SAMPLE_INFO, CNCMillingVectorEnv, CNCMillMaintenanceVectorEnv

__all__ = [
    "AUTORESET_MODES", "BOUND_MARGIN", "DEFAULT_COSTS", "DEFAULT_WINDOW", "N_FEATURES", "OBS_MODES", "PER_SAMPLE_INFO",
    "CNCMillingEnv", "CNCMillingVectorEnv", "CNCMillMaintenanceEnv", "CNCMillMaintenanceVectorEnv", "MaintenanceCosts",
    "default_workers", "estimation_reward", "observation_bounds", "pass_signals", "soh_from_action", "union_bounds",
]
