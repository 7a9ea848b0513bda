# Absolute PPO on CarryPhysics from scratch, with the budget, copies, rollout length and
# evaluation of ppo_residual_physics.yaml (pymunk world: a small budget).
algo: ppo
task: CarryPhysics
world: pymunk
action_mode: absolute
team: false
num_copies: 8
total_timesteps: 500000       # small: the pymunk world is ~15x slower
seed: 0
hyperparameters:
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
policy_kwargs:
  net_arch: [128, 128]
  activation_fn: relu
  log_std_init: -0.5
eval_freq: 50000
eval_episodes: 16
checkpoint_freq: 150000
log_dir: runs
run_name: ppo_absolute_physics
progress_bar: true
tensorboard: true
torch_threads: 1
