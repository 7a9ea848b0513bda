# Residual PPO on CarryPointContact: with point contacts the planner fixes the position
# fast but the orientation slowly (the expert often times out), so there is room to beat it.
algo: ppo
task: CarryPointContact
action_mode: residual
team: false
num_copies: 16
total_timesteps: 10000000     # a long run; the benchmark trains 1 M (configs/benchmark/learned.yaml), residual and absolute alike
seed: 0
hyperparameters:
  n_steps: 256                # episodes are long (often the full 300 steps)
  batch_size: 2048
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
eval_freq: 250000
eval_episodes: 32
checkpoint_freq: 500000
log_dir: runs
run_name: ppo_residual_pointcontact
progress_bar: true
tensorboard: true
torch_threads: 1
