# Residual SAC on SoftJet-v0, task "cruise" (docs/TRAINING.md, "Residual policies"):
# action = clip(base(obs) + 0.3 * a_nn, -1, 1), base the shipped CMA-ES crank-angle law
# optimized_cruise (1245.2), mu's layer zeroed (deterministic tanh(0) = 0: the
# untrained policy is the law), the log-std head starting at -1.5 (std 0.22 before tanh).
# Scored reward with command_change_cost 0.001, as ppo_cruise and sac_cruise.
# Measured (one core, 14 Dec 2026): 522 env steps/s per CPU-second (6,000-step run incl. 2,000 warm-up: 11.5 CPU-s; 270 steps/s wall, load ~8)
# -> n_timesteps for ~6.5-8 min of one core (longer in wall time on a busy machine).
SoftJet-v0:
  n_timesteps: !!float 200000
  policy: 'MlpPolicy'
  n_envs: 16
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  ent_coef: 'auto'
  env_kwargs:
    task: cruise
    command_change_cost: 0.001
  policy_kwargs: "dict(net_arch=[128, 128])"
  residual: "dict(base='optimized_cruise', scale=0.3, initial_log_std=-1.5)"
