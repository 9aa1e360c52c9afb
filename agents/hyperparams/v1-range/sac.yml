# SAC on the v1 roll and gust tasks over their whole range (every level, the nine training aircraft: see
# ppo.yml), through the native batched vector env with one sub-env per aircraft. Untuned: the
# settings of ../reduced/sac.yml, except the update ratio: 9 transitions per vector step and 2
# gradient steps per vector step (0.22 gradient steps per env step, not 1), which is what puts
# the 2e5-step budget within minutes on one core (the networks, not the simulation, set SAC's
# pace: 90-210 env steps/s at one gradient step per env step).

flexgym/RollRecovery-v1:
  native_vec_env: true
  env_kwargs: "dict(difficulty='mixed', randomize='train')"
  n_envs: 9
  # 2e5 steps = 333 episodes of 600 steps
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_starts: 5000
  buffer_size: 200000
  batch_size: 256
  learning_rate: !!float 7.3e-4
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[64, 64])"

flexgym/GustLoadAlleviation-v1:
  # the roll entry's settings on the gust task over its whole range
  native_vec_env: true
  env_kwargs: "dict(difficulty='mixed', randomize='train')"
  n_envs: 9
  # 2e5 steps = 1,667 episodes of 120 steps
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_starts: 5000
  buffer_size: 200000
  batch_size: 256
  learning_rate: !!float 7.3e-4
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[64, 64])"

flexgym/BankTracking-v1:
  # the roll entry's settings on the maneuver task over its whole range
  native_vec_env: true
  env_kwargs: "dict(difficulty='mixed', randomize='train')"
  n_envs: 9
  # 2e5 steps = 250 episodes of 800 steps
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_starts: 5000
  buffer_size: 200000
  batch_size: 256
  learning_rate: !!float 7.3e-4
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[64, 64])"

flexgym/GustLoadAlleviation-Turbulence-v1:
  # the gust entry's settings in continuous turbulence over the whole range
  native_vec_env: true
  env_kwargs: "dict(difficulty='mixed', randomize='train')"
  n_envs: 9
  # 2e5 steps = 1,000 episodes of 200 steps
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_starts: 5000
  buffer_size: 200000
  batch_size: 256
  learning_rate: !!float 7.3e-4
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[64, 64])"
