# Tiny run for the tests and a quick check of the pipeline (seconds, not a baseline).
algo: ppo
task: Carry
task_overrides: {max_cycles: 40}
action_mode: residual
num_copies: 2                 # 2 copies x 3 arms = 6 SB3 envs
total_timesteps: 768
seed: 0
hyperparameters: {n_steps: 64, batch_size: 128, n_epochs: 2, learning_rate: 3.0e-4, gamma: 0.99}
policy_kwargs: {net_arch: [32, 32]}
residual_init: zero
init_log_std: -2.0
eval_freq: 384
eval_episodes: 2
checkpoint_freq: 384
log_dir: runs
run_name: smoke
progress_bar: false
torch_threads: 1
verbose: 0
