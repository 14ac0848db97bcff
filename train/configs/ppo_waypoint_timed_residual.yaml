# Residual PPO on SoftJet3D-v0, task "waypoint" with a time cost (docs/TRAINING.md, "The waypoint
# return"): waypoint_time_cost 10 per second makes every step until the course is done cost 0.5,
# so that swimming the course faster pays (with the default 0 the progress terms sum to the
# distances closed whatever the time taken, and no policy can beat the heading controller by more
# than its command-change cost).
# action = clip(base(obs) + 0.5 * a_nn, -1, 1), base the heading controller (defaults, full crank),
# the network's output layer zeroed so that training starts AT the controller; log_std_init -1.0
# (exploration std 0.37 x 0.5). The controller's own gains show the room: on 20 courses
# k_r = 1 instead of 2 scores 231.9 against the defaults' 218.3 (199 steps against 214).
SoftJet3D-v0:
  n_timesteps: !!float 300000
  policy: 'MlpPolicy'
  n_envs: 32
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  env_kwargs:
    task: waypoint
    waypoint_time_cost: 10.0
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)"
  residual: "dict(base='heading_controller', scale=0.5)"
