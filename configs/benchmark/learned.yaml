# The benchmark's learned rows: who trains what, on which task, for how long, with which seeds.
# `python -m baselines.suite configs/benchmark/learned.yaml` trains every run that is missing
# (hours on 2 CPU cores), evaluates every seed of every row on the table's 100 episodes and
# writes docs/benchmark (table.md / table.json, curves, training.md).  Run folders are
# `<runs>/<row id>_<task>_s<seed>`; a run whose model exists is not trained again.
#
# trainer sb3:       python -m baselines.train CONFIG --set task=TASK --set total_timesteps=N --set seed=S ...
# trainer bc:        python -m baselines.collect_demos TASK (100 expert episodes, absolute mode, once per task)
#                    then python -m baselines.bc DEMOS --config CONFIG --seed S
# trainer benchmarl: python -m baselines.benchmarl TASK --algorithm ALGO --frames N --seed S (BenchMARL's venv)
# (trainer bc and PPO from a BC model, init_from: <bc row id>, are supported; not in this table's budget)
# budget: SB3 timesteps (one arm's step; 3 per copy step on the 3-arm tasks) or BenchMARL frames
#         (one copy step of every arm); a mapping gives a budget per task, `default` for the rest.
# seeds:  the training seeds, the file's `seeds` unless a row has its own: a list, or a mapping
#         per task as budget ({CarryPhysics: [0, 1, 2, 3, 4]}), `default` (else the file's) for the rest.
episodes: 100
episode_seed: 10000
builtins: [zero, random, expert, expert_absolute]
seeds: [0, 1, 2]
rows:
  - id: ppo_residual
    name: residual PPO
    trainer: sb3
    config: configs/train/ppo_residual_physics.yaml
    tasks: [CarryPointContact, CarryHeavy, CarryFriction, CarryObstacle, CarryDisturbance]
    budget: {CarryPointContact: 1000000, default: 500000}
    seeds: {CarryPointContact: [0, 1, 2, 3, 4]}
    configs: {CarryPointContact: configs/train/ppo_residual_pointcontact.yaml}
  - id: ppo_scratch
    name: PPO scratch
    trainer: sb3
    config: configs/train/ppo_absolute_physics.yaml
    tasks: [CarryPointContact, CarryPhysics]
    budget: {CarryPointContact: 1000000, default: 500000}
    configs: {CarryPointContact: configs/train/ppo_absolute_pointcontact.yaml}
  - id: mappo
    name: MAPPO (BenchMARL)
    trainer: benchmarl
    algorithm: mappo
    tasks: [CarryPointContact, Carry, CarryPhysics, CarryHeavy, CarryFourArm]
    budget: {Carry: 500000, CarryFourArm: 500000, default: 2000000}
    seeds: {CarryPhysics: [0, 1, 2, 3, 4]}
  - id: ippo
    name: IPPO (BenchMARL)
    trainer: benchmarl
    algorithm: ippo
    tasks: [CarryPointContact, Carry, CarryPhysics, CarryHeavy]
    budget: {Carry: 500000, default: 2000000}
    seeds: {CarryPointContact: [0, 1, 2, 3, 4]}
