# Residual PPO on SoftJet3D-v0, task "heading" (docs/TRAINING.md, "Residual policies"):
# action = clip(base(obs) + 0.3 * a_nn, -1, 1), base the heading controller (defaults, full crank), the network's output layer
# zeroed so that training starts AT the controller. Scored reward (command_change_cost the
# default 0.01). log_std_init -1.5: exploration std 0.22 x 0.3.
# Measured (one core, 14 Dec 2026): 541 env steps/s per CPU-second (8,192-step run: 15.1 CPU-s; 177 steps/s wall, load ~8)
# -> n_timesteps for ~6.8 min of one core (longer in wall time on a busy machine).
SoftJet3D-v0:
  n_timesteps: !!float 220000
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
    task: heading
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.5)"
  residual: "dict(base='heading_controller', scale=0.3)"
