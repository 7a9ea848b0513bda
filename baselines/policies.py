"""Trained SB3 models as per-agent policies, and the training side of them.

The policy interface (:class:`SB3AgentPolicy`, :class:`MLPPolicy` for exported actors,
:func:`load_policy`, :func:`read_meta`) lives in :mod:`vd_env.policy_files`, so that the
library's own commands (``vd-env render --policy model.zip``) load models without importing
the baselines; it is re-exported here.  This module adds what training needs: the algorithm
classes (:func:`algo_class`, with :class:`baselines.sb3_algos.VDSAC`) and :func:`load_model`.
"""

from __future__ import annotations

from pathlib import Path

from vd_env.policy_files import (  # noqa: F401  (the policy interface, re-exported)
    ALGOS,
    POLICY_FILES,
    MLPPolicy,
    SB3AgentPolicy,
    check_fit,
    is_policy_file,
    load_policy,
    read_meta,
    task_mismatch,
)


def algo_class(algo: str):
    """The SB3 class of ``algo`` ("ppo" or "sac"; SAC with the residual warm-up option)."""
    algo = algo.lower()
    if algo == "ppo":
        from stable_baselines3 import PPO

        return PPO
    if algo == "sac":
        from .sb3_algos import VDSAC

        return VDSAC
    raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")


def load_model(path: str | Path, env=None, device: str = "cpu", **kwargs):
    """Load a PPO/SAC model saved by :mod:`baselines` (the algorithm is read from the file)."""
    meta = read_meta(path)
    if "algo" not in meta:
        raise ValueError(f"{path}: cannot tell the algorithm (no vd_meta, unknown policy class)")
    return algo_class(meta["algo"]).load(str(path), env=env, device=device, **kwargs)


