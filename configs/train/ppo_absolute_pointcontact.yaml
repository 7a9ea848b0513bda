# Absolute PPO on CarryPointContact from scratch: the policy commands the whole joint torque
# (absolute_scale 50 N m per unit), no planner torque.  Same budget (total_timesteps), copies,
# rollout length, discount and evaluation as ppo_residual_pointcontact.yaml, so the two
# learning curves compare directly (the benchmark table in docs/benchmark/).
algo: ppo
task: CarryPointContact
action_mode: absolute
team: false
num_copies: 16
total_timesteps: 10000000     # a long run; the benchmark trains 1 M (configs/benchmark/learned.yaml), residual and absolute alike
seed: 0
hyperparameters:
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
policy_kwargs:
  net_arch: [128, 128]        # = baselines.bc's default
  activation_fn: relu
  log_std_init: -0.5
eval_freq: 250000
eval_episodes: 32
checkpoint_freq: 1000000
log_dir: runs
run_name: ppo_absolute_pointcontact
progress_bar: true
tensorboard: true
torch_threads: 1
