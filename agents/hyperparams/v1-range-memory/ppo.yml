# PPO with memory on the v1 roll task over its whole range: ../v1-range/ppo.yml (every level,
# the nine training aircraft, 36 native sub-envs, 1e6 steps) with RL Zoo's frame_stack: the
# policy sees its last 4 normalized observations (0.2 s at the task's 0.05 s agent step), from
# which it can estimate what one observation does not give: the rates' trends through the hard
# level's sensor noise, the elastic response and the aircraft it flies (the variants differ in
# stiffness, dihedral, payload and speed). The one change from ../v1-range/ppo.yml, so that the
# two compare memory alone.

flexgym/RollRecovery-v1:
  native_vec_env: true
  frame_stack: 4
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

flexgym/BankTracking-v1:
  # the same on the maneuver task (../v1-range/ppo.yml's entry with a 4-frame stack): the stack
  # gives the rates' trends through the hard level's noise and how fast the error closes
  native_vec_env: true
  frame_stack: 4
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

flexgym/GustLoadAlleviation-v1:
  # the same on the gust task (../v1-range/ppo.yml's entry with a 4-frame stack, 0.2 s at the
  # task's 0.05 s agent step): without preview one observation gives the gust only through the
  # load factor and the root moment it has already caused; the stack gives their trends, from
  # which the policy can tell the gust's ramp from the aircraft's own response
  native_vec_env: true
  frame_stack: 4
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
  # the same in continuous turbulence (../v1-range/ppo.yml's entry with a 4-frame stack): the
  # stack gives the trends of the load factor and the root moments, from which the policy can
  # tell the turbulence's low-frequency part from the aircraft's own response
  native_vec_env: true
  frame_stack: 4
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
