"""Baseline tool state-of-health estimators for cnc-gym, one interface (``cnc_gym.agents.baselines``):

* ``cnc_gym.agents.baselines`` -- the interface, the open-loop Taylor prior, maintenance policies;
* ``cnc_gym.agents.ekf`` -- the wear EKF (filterpy) on the simulator's own physics;
* ``cnc_gym.agents.supervised`` -- a torch MLP regressor of VB;
* ``cnc_gym.agents.rl`` -- stable-baselines3 PPO / DQN for estimation and maintenance;
* ``cnc_gym.agents.episodes`` -- recorded tool lives and exact replays of the envs;
* ``cnc_gym.agents.sb3_vec`` -- SB3 on the native vector env.
"""

if __name__ != "cnc_gym.agents":  # the folder imported by its pre-0.3 top-level name
    from cnc_gym._moved import old_name_error

    raise old_name_error(__name__, "cnc_gym.agents")
