# TD3 on SoftJet-v0, task "track" (rl-zoo3 format; see docs/TRAINING.md).
SoftJet-v0:
  n_timesteps: !!float 300000
  policy: 'MlpPolicy'
  n_envs: 16
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 1e-3
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 2
  noise_type: 'normal'
  noise_std: 0.3
  env_kwargs:
    task: track
    command_change_cost: 0.01
  policy_kwargs: "dict(net_arch=[128, 128])"
