# Residual PPO on CarryDisturbance (pymunk; random 25-50 N pushes on the box, comparable to the
# 50 N grips): the expert loses ~20% of the episodes to broken grasps.  Can a residual hold on?
algo: ppo
task: CarryDisturbance
world: pymunk
action_mode: residual
team: false
num_copies: 8                 # 8 copies x 3 arms = 24 SB3 envs
total_timesteps: 1000000      # the expert drops ~20% of the episodes to the pushes: room to learn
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
run_name: ppo_residual_disturbance
progress_bar: true
tensorboard: true
torch_threads: 1
