# PPO on the v1 roll task at its default (fast) fidelity, modal-reduced, through the native
# batched vector env (native_vec_env: flexgym's key, not RL Zoo's; agents/train.py). Not tuned:
# the settings of ../reduced/ppo.yml scaled to 32 aircraft and the 1e6-step budget of RL Zoo's
# MuJoCo runs; an Optuna search is still to come (issue: RL baselines by the book).

flexgym/RollRecovery-v1:
  native_vec_env: true
  # 32 envs x 128 steps = 4096 samples per update (6.8 episodes of 600 steps)
  n_envs: 32
  # 1e6 steps = 244 updates (~1,670 roll episodes)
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
  # the roll task's settings; 32 envs x 128 steps = 4096 samples per update (5 episodes of 800)
  n_envs: 32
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
