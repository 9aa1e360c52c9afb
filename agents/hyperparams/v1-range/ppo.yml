# PPO on the v1 tasks trained over their whole range: every episode's level drawn at reset
# (difficulty "mixed": easy, medium and hard alike) and the nine training aircraft
# (randomize "train": sigma x 0.85-1.35, pdih +- 0.05, payload x 0.8-1.2, 28-32 m/s), through the
# native batched vector env (native_vec_env: flexgym's key, not RL Zoo's), which flies one batch
# per aircraft: 36 sub-envs = 4 per aircraft. Otherwise the settings of ../v1/ppo.yml (untuned:
# the Optuna search is still to come). Checkpoints selected on 10 validation episodes
# (agents.train.VALIDATION_SEED), 20 times a run.

flexgym/RollRecovery-v1:
  native_vec_env: true
  env_kwargs: "dict(difficulty='mixed', randomize='train')"
  # 36 envs x 128 steps = 4608 samples per update (7.7 episodes of 600 steps)
  n_envs: 36
  # 1e6 steps = 217 updates (~1,670 roll episodes)
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

flexgym/GustLoadAlleviation-v1:
  native_vec_env: true
  # the roll entry's settings on the gust task: every level (difficulty "mixed") and the nine
  # training aircraft; 36 envs x 128 steps = 4608 samples per update (38 episodes of 120)
  env_kwargs: "dict(difficulty='mixed', randomize='train')"
  n_envs: 36
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

flexgym/BankTracking-v1:
  native_vec_env: true
  # the roll entry's settings on the maneuver task: every level (difficulty "mixed") and the
  # nine training aircraft; 36 envs x 128 steps = 4608 samples per update (5.8 episodes of 800)
  env_kwargs: "dict(difficulty='mixed', randomize='train')"
  n_envs: 36
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

flexgym/GustLoadAlleviation-Turbulence-v1:
  native_vec_env: true
  # the gust entry's settings in continuous turbulence: every level (difficulty "mixed", sigma_w
  # 0.5 / 1 / 2 m/s) and the nine training aircraft; 36 envs x 128 steps = 4608 samples per
  # update (23 episodes of 200)
  env_kwargs: "dict(difficulty='mixed', randomize='train')"
  n_envs: 36
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
