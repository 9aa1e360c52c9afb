# SAC at the fastest fidelity, `modal-reduced` (modal structure, balanced-truncation UVLM of
# 125 states, nonlinear rigid body): the same settings as ../sac.yml except the budgets.
# One core ran SAC at 90-210 env steps/s there in these runs (one gradient step per env step:
# the networks, not the simulation, set the pace), so the budgets grow 6x.

flexgym/RollRecovery-v0:
  n_envs: 1
  # 50k steps = 83 episodes of 600 steps
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  # observations normalized (running mean/std, frozen at evaluation); rewards left raw as in
  # RL Zoo's SAC settings: the entropy temperature is tuned against the raw reward scale
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  # 1000 random steps (~1.7 episodes) before learning
  learning_starts: 1000
  buffer_size: 100000
  batch_size: 256
  learning_rate: !!float 7.3e-4
  # horizon 50 steps = 2.5 s; the reward is dense (|phi| every step), so a short horizon is enough
  gamma: 0.98
  tau: 0.02
  # update in bursts of 8 (same number of gradient steps as 1/1, fewer Python round trips)
  train_freq: 8
  gradient_steps: 8
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[64, 64])"

flexgym/GustLoadAlleviation-v0:
  n_envs: 1
  # 30k steps = 250 gust encounters of 120 steps
  n_timesteps: !!float 3e4
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_starts: 500
  buffer_size: 100000
  batch_size: 256
  learning_rate: !!float 7.3e-4
  gamma: 0.98
  tau: 0.02
  train_freq: 8
  gradient_steps: 8
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[64, 64])"
