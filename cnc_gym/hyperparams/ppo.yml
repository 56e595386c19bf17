# rl-zoo3 hyper-parameters of PPO (stable-baselines3) for the cnc-gym environments.
#
#   python -m rl_zoo3.train --algo ppo --env CNCMill-v0 --gym-packages cnc_gym \
#       --conf-file $(python -c "import cnc_gym.hyperparams as h; print(h.path('ppo'))")
#
# env_kwargs: short, cheap tool lives that still run the whole physics (see each comment);
# remove them (or override with --env-kwargs) for the calibrated 5 kHz, ~330-pass lives.
# A command-line --env-kwargs REPLACES this env_kwargs dict (rl-zoo3 does not merge them).

CNCMill-v0:
  env_kwargs:
    # 4 x the calibrated wear rate: a steel-slot tool lasts ~85 passes instead of ~330, so an
    # episode is still a whole life (new tool -> VB limit, termination) with all three wear
    # stages, just compressed; SOH spans 1 -> 0 in every episode.
    wear_scale: 4.0
    # 1 kHz physics instead of 5 kHz: every sample still simulated, ~3.5x cheaper steps
    # (3.7 ms vs 13 ms per pass here); tooth-passing (~130 Hz) stays below Nyquist (500 Hz),
    # the drive responds slower (docs/model.md s6), the features keep their wear trend.
    sample_rate: 1000.0
    # pass_budget is left at the scenario's (1000 passes): with wear_scale 4 every tool
    # terminates (VB limit) long before it, so no life is cut short by truncation.
    # realism "shop" (default) and noise 1 (nominal) are kept: the task stays the real one.
  normalize: true            # VecNormalize: features span N m, rad/s, A, m and s
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  n_steps: 256               # 4 x 256 = 1024 passes per rollout: ~12 tool lives
  batch_size: 128
  n_epochs: 10
  # The estimate does not change the tool's future (a contextual bandit with a reward per
  # pass): a short horizon makes the value function easy to fit.
  gamma: 0.9
  gae_lambda: 0.9
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(log_std_init=-1.0, ortho_init=False, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

CNCMillMaintenance-v0:
  env_kwargs:
    wear_scale: 4.0          # as above: ~85-pass tool lives
    sample_rate: 1000.0      # as above
    # a shift of 300 passes (default 600): ~3-4 tools, so every episode has several
    # replace-or-continue trade-offs (scrap, breakage) at half the cost
    shift_passes: 300
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  n_steps: 256
  batch_size: 128
  n_epochs: 10
  gamma: 0.99                # a late replacement costs only passes later (scrap, breakage)
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.01
