"""The repository's training and evaluation code for vd-env: RL agents, imitation, the
benchmark table and the developer tools. It is not installed with ``vd-env`` (the wheel holds
``vd_env`` alone; a top-level ``baselines`` would clash with OpenAI Baselines on PyPI): run it
from a clone, ``python -m baselines.<module> ...`` from the repository's root.

* :mod:`baselines.vec_env`: a native Stable-Baselines3 ``VecEnv`` with parameter sharing
  (one slot per arm) or one slot per team.
* :mod:`baselines.train`: PPO / SAC from a YAML config (``configs/train/``), residual or
  absolute actions, checkpoints, evaluation, resume; :mod:`baselines.callbacks` (evaluation
  during training), :mod:`baselines.sb3_algos` (SB3 additions for residual learning).
* :mod:`baselines.policies`: saved models as per-agent PettingZoo policies.
* :mod:`baselines.evaluation`: evaluate any per-agent policy (the expert,
  :class:`vd_env.policies.ExpertPolicy`, included) the same way.
* :mod:`baselines.benchmark` and :mod:`baselines.suite`: the benchmark table.
* :mod:`baselines.collect_demos`: expert demonstrations (Minari + per-agent arrays).
* :mod:`baselines.bc`: behaviour cloning into an SB3 policy that PPO can start from.
* :mod:`baselines.rllib`: multi-agent PPO (one shared policy) on RLlib, many processes or a
  Ray cluster (the ``rllib`` extra, in its own venv).
* :mod:`baselines.benchmarl`: the tasks as a BenchMARL task; MAPPO / IPPO / MASAC in one
  command (the ``benchmarl`` extra, in its own venv); :mod:`baselines.torchrl_env`, a batched
  TorchRL env.
* :mod:`baselines.faults` (the reliability campaign) and :mod:`baselines.peers` (speed against
  the field's envs): developer tools.

Most need the ``rl`` extra (torch, stable-baselines3, minari); :mod:`baselines.evaluation`
with the built-in policies and :mod:`baselines.peers` do not.
"""
