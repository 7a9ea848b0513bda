"""Behaviour cloning from the per-agent demonstrations of :mod:`baselines.collect_demos`.

    python -m baselines.collect_demos Carry --episodes 100 --out demos/ --action-mode absolute
    python -m baselines.bc demos/Carry_expert_absolute.npz --out runs/bc_carry \\
        --config configs/train/ppo_absolute_carry.yaml
    python -m baselines.train configs/train/ppo_absolute_carry.yaml --set init_from=runs/bc_carry/bc_model.zip

One network for every agent (parameter sharing, as in :mod:`baselines.vec_env`): the
``(T, n, D)`` observations and ``(T, n, M)`` actions are flattened to ``T n`` samples, and an
SB3 ``ActorCriticPolicy`` (PPO's ``MlpPolicy``) is fitted by mean squared error between its
mean action and the expert's, over the joints that act (the observation's ``active`` block:
locked joints and padding are ignored by the env, so by the loss too).  Its value head is
fitted to the demonstrations' discounted returns (``value_gamma``; off with
``--no-value``), so PPO fine-tuning does not start with a random critic.

The result is saved as a PPO model (``OUT/bc_model.zip``, with ``vd_meta``) that
:mod:`baselines.policies` loads and :mod:`baselines.train`'s ``init_from`` starts from (the
architecture must match the training config: pass it with ``--config``).

In residual mode the expert's action is 0, so cloning it is trivial (a zero-initialised
residual policy already is the expert); absolute mode is the interesting case, where the
expert's action is the observed ``tau`` block (``tau^i / absolute_scale``).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vd_env.env.core import observation_layout
from vd_env.validation import number_arg, whole_arg


def _block(max_joints: int, name: str) -> slice:
    start = 0
    for block, size, _ in observation_layout(max_joints):
        if block == name:
            return slice(start, start + size)
        start += size
    raise KeyError(name)


def discounted_returns(rewards: np.ndarray, episode: np.ndarray, gamma: float) -> np.ndarray:
    """Per-step discounted return to the end of its episode."""
    out = np.zeros(len(rewards), dtype=np.float64)
    running = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        if t == len(rewards) - 1 or episode[t + 1] != episode[t]:
            running = 0.0
        running = rewards[t] + gamma * running
        out[t] = running
    return out


@dataclass
class BCResult:
    model: object
    path: Path | None
    train_loss: float
    val_loss: float
    value_loss: float | None
    samples: int


def behaviour_cloning(demos, *, out: str | Path | None = None, net_arch=None, activation_fn: str = "relu",
                      epochs: int = 100, batch_size: int = 256, learning_rate: float = 1e-3, seed: int = 0,
                      value_gamma: float | None = 0.99, val_fraction: float = 0.1, log_std_init: float = -1.0,
                      device: str = "cpu", verbose: int = 1) -> BCResult:
    """Fit a shared policy to ``demos`` (an ``.npz`` path or :func:`load_demos` dict).

    Args:
        net_arch: SB3 ``net_arch`` (list or ``{pi: [...], vf: [...]}``); default ``[128, 128]``
            (with ReLU: the expert's action is a masked copy of inputs, which ReLU nets fit
            more precisely than tanh nets).
        epochs: passes over the training samples.
        value_gamma: discount of the value targets; None: leave the value head untrained.
        val_fraction: fraction of the episodes held out to report ``val_loss``.
        log_std_init: the saved policy's exploration log std (PPO fine-tuning starts there).
    """
    import torch as th
    from stable_baselines3 import PPO

    from .collect_demos import load_demos
    from .train import ACTIVATIONS, model_meta
    from .vec_env import MultiArmVecEnv

    data = load_demos(demos) if not isinstance(demos, dict) else demos
    meta = data["meta"]
    obs, actions = data["obs"], data["actions"]
    T, n, D = obs.shape
    M = actions.shape[2]
    rng = np.random.default_rng(seed)
    th.manual_seed(seed)
    episodes = np.unique(data["episode"])
    n_val = int(round(val_fraction * len(episodes))) if len(episodes) > 1 else 0
    val_eps = set(rng.choice(episodes, size=n_val, replace=False).tolist()) if n_val else set()
    is_val = np.isin(data["episode"], list(val_eps))
    returns = discounted_returns(data["rewards"], data["episode"], value_gamma) if value_gamma is not None else None

    def flat(x, mask):
        return x[mask].reshape((-1,) + x.shape[2:])

    active = _block(M, "active")
    tr_obs, va_obs = flat(obs, ~is_val), flat(obs, is_val)
    actions = np.clip(actions, -1.0, 1.0)  # the env clips: beyond +-1 is the same action
    tr_act, va_act = flat(actions, ~is_val), flat(actions, is_val)
    tr_ret = np.repeat(returns[~is_val], n) if returns is not None else None

    env = MultiArmVecEnv(meta["task"], 1, world=meta.get("world", "virtual"), action_mode=meta["action_mode"],
                         **meta.get("overrides", {}))
    if env.obs_size != D or env.max_joints != M:
        raise ValueError(f"demos have obs {D}, actions {M}; the task's env has {env.obs_size}, {env.max_joints}")
    import torch.nn as nn

    policy_kwargs = {"net_arch": net_arch if net_arch is not None else [128, 128],
                     "activation_fn": getattr(nn, ACTIVATIONS[activation_fn]), "log_std_init": float(log_std_init)}
    model = PPO("MlpPolicy", env, policy_kwargs=policy_kwargs, seed=seed, device=device, verbose=0)
    cfg_like = {"algo": "ppo", "task": meta["task"], "task_overrides": meta.get("overrides", {}),
                "action_mode": meta["action_mode"], "world": meta.get("world", "virtual"), "team": False}
    model.vd_meta = {**model_meta(cfg_like, env), "bc": {"demos": str(demos) if not isinstance(demos, dict) else None}}
    policy = model.policy
    policy.set_training_mode(True)
    params = [p for name, p in policy.named_parameters() if name != "log_std"]
    opt = th.optim.Adam(params, lr=learning_rate)
    steps_per_epoch = -(-int((~is_val).sum() * n) // batch_size)
    sched = th.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, epochs * steps_per_epoch))  # to 0 at the end

    def mean_action(o):
        features = policy.extract_features(o, policy.pi_features_extractor)
        return policy.action_net(policy.mlp_extractor.forward_actor(features))

    def value(o):
        features = policy.extract_features(o, policy.vf_features_extractor)
        return policy.value_net(policy.mlp_extractor.forward_critic(features)).squeeze(-1)

    def loss_of(o, a):
        mask = o[:, active]
        err = (mean_action(o) - a) ** 2 * mask
        return err.sum() / mask.sum().clamp_min(1.0)

    to = lambda x: th.as_tensor(np.asarray(x, dtype=np.float32), device=policy.device)  # noqa: E731
    obs_t, act_t = to(tr_obs), to(tr_act)
    ret_t = to(tr_ret) if tr_ret is not None else None
    ret_scale = float(np.std(tr_ret) + 1e-6) if tr_ret is not None else 1.0
    N = len(obs_t)
    last, vlast = float("nan"), None
    for epoch in range(epochs):
        perm = th.as_tensor(rng.permutation(N))
        total, vtotal, count = 0.0, 0.0, 0
        for start in range(0, N, batch_size):
            idx = perm[start:start + batch_size]
            loss = loss_of(obs_t[idx], act_t[idx])
            vloss = None
            if ret_t is not None:
                vloss = (((value(obs_t[idx]) - ret_t[idx]) / ret_scale) ** 2).mean()
                loss_all = loss + vloss
            else:
                loss_all = loss
            opt.zero_grad()
            loss_all.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * len(idx)
            vtotal += float(vloss.detach()) * len(idx) if vloss is not None else 0.0
            count += len(idx)
        last = total / count
        vlast = vtotal / count if ret_t is not None else None
        if verbose and (epoch % max(1, epochs // 10) == 0 or epoch == epochs - 1):
            value_part = f", value mse (scaled) {vlast:.3e}" if vlast is not None else ""
            print(f"epoch {epoch + 1}/{epochs}: action mse {last:.3e}{value_part}")
    policy.set_training_mode(False)
    with th.no_grad():
        val = float(loss_of(to(va_obs), to(va_act))) if len(va_obs) else float("nan")
    if verbose:
        print(f"held-out action mse {val:.3e} on {len(va_obs)} samples ({n_val} episodes)")
    path = None
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        model.vd_meta["bc"].update({"train_loss": last, "val_loss": val, "samples": int(N), "epochs": epochs})
        path = out / "bc_model.zip"
        model.save(str(path))
        (out / "bc.json").write_text(json.dumps(model.vd_meta, indent=2))
    env.close()
    return BCResult(model, path, last, val, vlast, int(N))


def main(argv: list[str] | None = None) -> int:
    import yaml

    p = argparse.ArgumentParser(
        prog="python -m baselines.bc", description="Behaviour cloning (see the module docstring)."
    )
    p.add_argument("demos", help="per-agent .npz from baselines.collect_demos")
    p.add_argument("--out", required=True, help="output folder (bc_model.zip, bc.json)")
    p.add_argument("--config", help="training config whose policy_kwargs (net_arch, activation_fn) to use")
    p.add_argument("--epochs", type=whole_arg("--epochs", minimum=1), default=100)
    p.add_argument("--batch-size", type=whole_arg("--batch-size", minimum=1), default=256)
    p.add_argument("--lr", type=number_arg("--lr", positive=True), default=1e-3)
    p.add_argument("--seed", type=whole_arg("--seed", minimum=0), default=0)
    p.add_argument(
        "--log-std", type=number_arg("--log-std"), default=-1.0, help="exploration log std saved with the policy"
    )
    p.add_argument("--no-value", action="store_true", help="do not fit the value head")
    p.add_argument(
        "--gamma",
        type=number_arg("--gamma", minimum=0.0, maximum=1.0),
        default=0.99,
        help="discount of the value targets",
    )
    args = p.parse_args(argv)
    net_arch, act = None, "relu"
    if args.config:
        from .train import load_config

        cfg = load_config(args.config)
        net_arch = cfg["policy_kwargs"].get("net_arch")
        act = cfg["policy_kwargs"].get("activation_fn", "tanh")  # SB3's default
        if cfg["algo"] != "ppo" or cfg["team"]:
            print("error: --config must be a PPO config with team: false", flush=True)
            return 2
    res = behaviour_cloning(args.demos, out=args.out, net_arch=net_arch, activation_fn=act, epochs=args.epochs,
                            batch_size=args.batch_size, learning_rate=args.lr, seed=args.seed,
                            value_gamma=None if args.no_value else args.gamma, log_std_init=args.log_std)
    print(yaml.safe_dump({"model": str(res.path), "train_loss": res.train_loss, "val_loss": res.val_loss,
                          "samples": res.samples}, sort_keys=False), end="")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
