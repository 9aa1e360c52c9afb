# PPO at the fastest fidelity, `modal-reduced` (modal structure, balanced-truncation UVLM of
# 125 states, nonlinear rigid body): the same settings as ../ppo.yml except the budgets.
# Uncontended, one core runs PPO at ~1,300 env steps/s there (roll), against the ~35 of the
# shipped modal-linear runs on the loaded machine, so the budgets grow 27x (roll) and 25x (gust)
# for the same wall time; still 2.5-5x below RL Zoo's 1e6 MuJoCo budgets.

flexgym/RollRecovery-v0:
  # 4 envs x 256 steps = 1024 samples per update (1.7 episodes of 600 steps; GAE bootstraps
  # the cut episodes)
  n_envs: 4
  # 400k steps = 390 updates of 1024 samples (~670 roll episodes)
  n_timesteps: !!float 4e5
  policy: 'MlpPolicy'
  # observations are already scaled to order one, VecNormalize removes the rest; the reward is
  # in [0, 1] per step, normalizing it keeps the value targets order one over 600-step episodes
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256
  batch_size: 64
  n_epochs: 10
  # horizon 1/(1-0.99) = 100 steps = 5 s at 20 Hz: the bank-recovery time scale
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  # small initial exploration noise (std 0.37 of full deflection): random full-scale aileron
  # commands depart the envelope and waste the short budget
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

flexgym/GustLoadAlleviation-v0:
  # a 6 s episode is 120 agent steps: 4 x 128 = 512 samples = 4.3 gust encounters per update
  n_envs: 4
  # 200k steps = 390 updates of 512 samples (~1,670 gust encounters)
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 128
  batch_size: 64
  n_epochs: 10
  # the root-moment peak follows the gust within ~1 s (20 steps): a 50-step horizon suffices
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
