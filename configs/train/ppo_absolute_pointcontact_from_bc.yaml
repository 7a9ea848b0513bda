# Absolute PPO on CarryPointContact started from behaviour cloning of the absolute-mode expert
# (python -m baselines.collect_demos CarryPointContact --episodes 100 --out demos/ --action-mode absolute;
# python -m baselines.bc demos/CarryPointContact_expert_absolute.npz --out runs/bc_pointcontact
#   --config configs/train/ppo_absolute_pointcontact.yaml).  Otherwise ppo_absolute_pointcontact.yaml, with a
# smaller budget; the BC policy keeps its exploration log std (-1), its value head is pre-fitted.
algo: ppo
task: CarryPointContact
action_mode: absolute
team: false
num_copies: 16
total_timesteps: 3000000
seed: 0
init_from: runs/bc_pointcontact/bc_model.zip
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
  # log_std: the BC model's (-1)
eval_freq: 250000
eval_episodes: 32
checkpoint_freq: 1000000
log_dir: runs
run_name: ppo_absolute_pointcontact_from_bc
progress_bar: true
tensorboard: true
torch_threads: 1
