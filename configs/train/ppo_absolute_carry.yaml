# Absolute PPO on Carry from scratch: the policy commands the whole joint torque
# (absolute_scale 50 N m per unit), no planner torque added.  The expert's action would be
# the observation's tau block; this run has to discover it.  (To start from behaviour cloning:
# python -m baselines.bc ... then --set init_from=PATH/bc_model.zip.)
algo: ppo
task: Carry
action_mode: absolute
team: false
num_copies: 16
total_timesteps: 5000000
seed: 0
hyperparameters:
  n_steps: 128
  batch_size: 1024
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
policy_kwargs:
  net_arch: [128, 128]        # = baselines.bc's default, so init_from a BC model fits
  activation_fn: relu
  log_std_init: -0.5
eval_freq: 250000
eval_episodes: 32
checkpoint_freq: 500000
log_dir: runs
run_name: ppo_absolute_carry
progress_bar: true
tensorboard: true
torch_threads: 1
