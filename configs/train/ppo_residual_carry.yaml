# Residual PPO on Carry: every arm an agent, one shared policy (parameter sharing).
# The policy's action is added to the planner's torque tau^i (residual_scale 10 N m per unit),
# so at initialisation (actor output layer zero, std exp(-2) = 0.14) it acts as the expert.
algo: ppo
task: Carry
action_mode: residual
team: false
num_copies: 16                # 16 copies x 3 arms = 48 SB3 envs
total_timesteps: 3000000      # slot steps (1 M copy-steps, ~10 k episodes)
seed: 0
hyperparameters:
  n_steps: 128                # x 48 envs = 6144 samples per rollout
  batch_size: 1024
  n_epochs: 5
  learning_rate: 3.0e-4
  gamma: 0.99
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
eval_freq: 150000
eval_episodes: 32
checkpoint_freq: 300000
log_dir: runs
run_name: ppo_residual_carry
progress_bar: true
tensorboard: true
torch_threads: 1
