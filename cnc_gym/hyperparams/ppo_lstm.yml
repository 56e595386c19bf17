# rl-zoo3 hyper-parameters of recurrent PPO (sb3_contrib RecurrentPPO, rl-zoo3's "ppo_lstm")
# for CNCMill-v0: the LSTM carries the tool's history along its life (wear is hidden; one
# pass's features are noisy, a life of them is not).
#
#   python -m rl_zoo3.train --algo ppo_lstm --env CNCMill-v0 --gym-packages cnc_gym --num-threads 1 \
#       --conf-file $(python -c "import cnc_gym.hyperparams as h; print(h.path('ppo_lstm'))")
#
# A command-line --env-kwargs REPLACES this env_kwargs dict (rl-zoo3 does not merge them).

CNCMill-v0:
  env_kwargs:
    # 4 x the calibrated wear rate: a steel-slot tool lasts ~85 passes instead of ~330 -- still
    # a whole life (new tool -> VB limit, termination, SOH 1 -> 0) in every episode.
    wear_scale: 4.0
    # 1 kHz physics instead of 5 kHz: every sample still simulated, steps ~3x cheaper; the
    # tooth-passing frequency (~130 Hz) stays below Nyquist; the drive responds slower
    # (docs/model.md s6).
    sample_rate: 1000.0
    # pass_budget stays the scenario's (1000): every tool terminates at its VB limit first.
    # realism "shop" and noise 1 (the defaults) are kept: the real task.
  normalize: true            # VecNormalize: features span N m, rad/s, A, m and s
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: 'MlpLstmPolicy'
  n_steps: 128               # 4 x 128 = 512 passes per rollout (~6 tool lives)
  batch_size: 128
  n_epochs: 4                # 4 passes over each rollout: the LSTM update dominates the wall time
  gamma: 0.9                 # the estimate does not change the tool's future: short horizon
  gae_lambda: 0.9
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(log_std_init=-1.0, ortho_init=False, lstm_hidden_size=64,
                       enable_critic_lstm=True, net_arch=dict(pi=[64], vf=[64]))"
