# Residual PPO on CarryPhysics (pymunk contact physics, ~3000 SB3 steps/s on one core, ~5x
# slower than the virtual world), so a small budget.  The world defaults to the task's own
# (pymunk); it is spelled out here for clarity.
algo: ppo
task: CarryPhysics
world: pymunk
action_mode: residual
team: false
num_copies: 8                 # 8 copies x 3 arms = 24 SB3 envs
total_timesteps: 500000       # small: the pymunk world is ~15x slower
seed: 0
hyperparameters:
  n_steps: 256                # x 24 envs = 6144 samples per rollout
  batch_size: 1024
  n_epochs: 5
  learning_rate: 3.0e-4
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: 0.03
policy_kwargs:
  net_arch: {pi: [128, 128], vf: [128, 128]}
  activation_fn: tanh
residual_init: zero
init_log_std: -2.0
eval_freq: 50000
eval_episodes: 16
checkpoint_freq: 150000
log_dir: runs
run_name: ppo_residual_physics
progress_bar: true
tensorboard: true
torch_threads: 1
