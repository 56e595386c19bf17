"""Baseline tool state-of-health estimators for cnc-gym, one interface (``agents.baselines``):

* ``agents.baselines`` -- the interface, the open-loop Taylor prior, maintenance policies;
* ``agents.ekf`` -- the wear EKF (filterpy) on the simulator's own physics;
* ``agents.supervised`` -- a torch MLP regressor of VB;
* ``agents.rl`` -- stable-baselines3 PPO / DQN for estimation and maintenance;
* ``agents.episodes`` -- recorded tool lives and exact replays of the envs;
* ``agents.sb3_vec`` -- SB3 on the native vector env.
"""
