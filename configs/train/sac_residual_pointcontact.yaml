# Residual SAC on CarryPointContact.  Warm-up samples the (zero-mean, small-noise) policy,
# not uniform random torques, so the first transitions are near the expert's.
algo: sac
task: CarryPointContact
action_mode: residual
team: false
num_copies: 4                 # 4 copies x 3 arms = 12 SB3 envs
total_timesteps: 1000000
seed: 0
hyperparameters:
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  learning_rate: 3.0e-4
  gamma: 0.99
  tau: 0.005
  train_freq: 1               # every vec step (12 transitions) ...
  gradient_steps: 2           # ... two gradient steps
  ent_coef: auto
policy_kwargs:
  net_arch: [256, 256]
  activation_fn: relu
residual_init: zero
init_log_std: -2.0
sac_warmup: policy
eval_freq: 100000
eval_episodes: 16
checkpoint_freq: 200000
checkpoint_replay_buffer: false
log_dir: runs
run_name: sac_residual_pointcontact
progress_bar: true
tensorboard: true
torch_threads: 1
