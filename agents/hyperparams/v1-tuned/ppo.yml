# agents.tune (python -m agents.tune --env <id> --base agents/hyperparams/v1-range/ppo.yml --trials 16 --steps 200000), per task:
# flexgym/RollRecovery-v1: best of 16 of 16 TPE trials x 200000 env steps on validation seeds (trial 15, score 546.0); see tune_ppo_RollRecovery-v1.json
# flexgym/BankTracking-v1: best of 16 of 16 TPE trials x 200000 env steps on validation seeds (trial 7, score 590.6); see tune_ppo_BankTracking-v1.json
flexgym/RollRecovery-v1:
  native_vec_env: true
  env_kwargs: dict(difficulty='mixed', randomize='train')
  n_envs: 36
  n_timesteps: 1000000.0
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  n_steps: 128
  batch_size: 512
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 0.00015700199751081425
  clip_range: 0.1
  ent_coef: 0.0035622359495139527
  policy_kwargs: dict(log_std_init=-0.2957, net_arch=dict(pi=[128, 128], vf=[128,
    128]))
flexgym/BankTracking-v1:
  native_vec_env: true
  env_kwargs: dict(difficulty='mixed', randomize='train')
  n_envs: 36
  n_timesteps: 1000000.0
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  n_steps: 256
  batch_size: 128
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.9
  learning_rate: 5.247544485517223e-05
  clip_range: 0.2
  ent_coef: 2.6752041424464527e-07
  policy_kwargs: dict(log_std_init=-1.9766, net_arch=dict(pi=[64, 64], vf=[64, 64]))
