# rl-zoo3 hyper-parameters of DQN (stable-baselines3) for CNCMillMaintenance-v0, whose action
# is Discrete(2) (0 = continue, 1 = replace the tool); CNCMill-v0's Box action (an SOH
# estimate) is not for DQN.
#
#   python -m rl_zoo3.train --algo dqn --env CNCMillMaintenance-v0 --gym-packages cnc_gym --num-threads 1 \
#       --conf-file $(python -c "import cnc_gym.hyperparams as h; print(h.path('dqn'))")
#
# A command-line --env-kwargs REPLACES this env_kwargs dict (rl-zoo3 does not merge them).

CNCMillMaintenance-v0:
  env_kwargs:
    # 4 x the calibrated wear rate: a tool lasts ~85 passes instead of ~330, so a shift sees
    # several tools wear out (with their own drawn wear rates).
    wear_scale: 4.0
    # 1 kHz physics instead of 5 kHz: every sample still simulated, steps ~3x cheaper
    # (docs/model.md s6).
    sample_rate: 1000.0
    # a 300-pass shift (default 600): ~3-4 tool lives per episode, every replace-or-continue
    # trade-off (tool cost, scrap, breakage past the limit) in an episode of half the length.
    shift_passes: 300
  # observations only: the replay buffer keeps raw observations and SB3 normalises them at
  # sampling; rewards stay in their own units (+1 a part, -10 a tool, -50 scrap, -210 a break)
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_envs: 1
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  learning_rate: !!float 5e-4
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 64
  # a gradient step per pass: the update (~1 ms) is cheap next to a pass (~4 ms), and in a
  # short run it learns about twice as fast as train_freq 4 (episode return after 6000
  # passes: -445 vs -948, seed 0)
  train_freq: 1
  gradient_steps: 1
  target_update_interval: 500
  gamma: 0.99                # a late replacement is paid passes later (scrap, breakage)
  # random exploration replaces the tool every other pass (-10 each): explore briefly
  exploration_fraction: 0.1
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.02
  policy_kwargs: "dict(net_arch=[64, 64])"
