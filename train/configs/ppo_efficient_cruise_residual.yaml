# Residual PPO on SoftJet-v0, task "efficient_cruise" (docs/TRAINING.md, "Residual policies"):
# action = clip(base(obs) + 0.3 * a_nn, -1, 1), base the shipped CMA-ES crank-angle law
# optimized_efficient_cruise (return 407.6 on the nominal vehicle), the network's output layer
# zeroed so that training starts AT the law. Scored reward (command_change_cost left at the
# default 0.01, the law's and the evaluation's). log_std_init -1.5: exploration std 0.22 x 0.3.
# Measured (one core, 14 Dec 2026): 884 env steps/s per CPU-second (8,192-step run: 9.3 CPU-s; 468 steps/s wall on the shared machine, load ~8)
# -> n_timesteps for ~6.6 min of one core (longer in wall time on a busy machine).
SoftJet-v0:
  n_timesteps: !!float 350000
  policy: 'MlpPolicy'
  n_envs: 32
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_1e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  env_kwargs:
    task: efficient_cruise
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.5)"
  residual: "dict(base='optimized_efficient_cruise', scale=0.3)"
