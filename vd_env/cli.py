"""The ``vd-env`` command line: plan, check, reproduce, bench.

Bad input exits with status 2 and a one-line message naming the problem, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import __version__
from .bench import MAX_SECONDS as MAX_BENCH_SECONDS
from .validation import MAX_SECONDS, number_arg, whole_arg, writable_target


class UserError(Exception):
    """An error in what the user asked for (shown without a traceback)."""


#: Most integration steps ``plan`` runs (every step is stored: about 1 KB each for the
#: paper's cases); the paper's runs take 1000.
MAX_PLAN_STEPS = 200_000


def _scenario(name: str):
    from .resources import config_path
    from .scenario import load_scenario

    try:
        return load_scenario(config_path(name))
    except FileNotFoundError as exc:
        raise UserError(str(exc)) from None


def _singular_note(verdict) -> str:
    """Where a run passed singular postures (for plan's and check's messages)."""
    arms = verdict.singular_arms()
    return "; ".join(f"{arm}'s sigma_min fell to {s:.2g} at t = {t:.2f} s (the planner's floor, "
                     f"singularity.threshold, is {verdict.floor:g})" for arm, (s, t) in arms.items())


def cmd_plan(args: argparse.Namespace) -> int:
    from .paper.metrics import summarize
    from .planner.rollout import CHAIN_TOLERANCE, chain_verdict, simulate

    out = writable_target(args.out, "--out", UserError)
    if out.suffix != ".npz":
        raise UserError(f"--out must name a .npz file, got {args.out!r}")
    if not out.parent.exists():
        raise UserError(f"--out: folder {str(out.parent)!r} does not exist")
    sc = _scenario(args.config)
    duration = sc.duration if args.duration is None else args.duration
    dt = sc.dt if args.dt is None else args.dt
    if duration / dt > MAX_PLAN_STEPS:
        raise UserError(f"{duration:g} s in steps of {dt:g} s is {duration / dt:.3g} steps; plan runs at most "
                        f"{MAX_PLAN_STEPS} (shorten --duration or lengthen --dt)")
    traj = simulate(sc, duration=args.duration, dt=args.dt, law=args.law)
    traj.save(out, scenario=sc.name, law=args.law, arms=",".join(sc.arm_names))
    s = summarize(traj)
    print(
        f"{sc.name}: {len(traj.t) - 1} steps of {traj.t[1] - traj.t[0]:g} s -> {out}\n"
        f"  final error {s.final_position_error:.2e} m, {s.final_orientation_error:.2e} rad; "
        f"worst closed-chain error {s.worst_constraint_error:.1e} m; "
        f"energy {'rose' if s.energy_rose else 'never rose'}"
    )
    verdict = chain_verdict(sc, traj)
    if not verdict.held:  # a plan that opened its own closed chain did not succeed
        note = _singular_note(verdict)
        print(f"vd-env: plan failed: the closed chain opened by {verdict.worst_error:.2g} m at t = "
              f"{verdict.worst_time:.2f} s (tolerance {CHAIN_TOLERANCE:g} m)" + (f"; {note}" if note else "")
              + "; vd-env check reports where", file=sys.stderr)
        return 1
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    """Reachability at the start pose and the target (every arm), then a dry run of the plan
    (what ``plan`` will meet): the closed-chain error and each arm's smallest singular value
    along it against the planner's floor.  Exit status 1 when any check fails."""
    from .planner.rollout import CHAIN_TOLERANCE, chain_verdict, simulate
    from .scenario import initial_sigma_min, relative_shortfall, target_shortfall

    sc = _scenario(args.config)
    def vec(values) -> str:
        return "[" + ", ".join(f"{float(v):.4g}" for v in values) + "]"

    print(f"{sc.name}: {sc.n_arms} arms, target {vec(sc.target)}, M_c {vec(sc.inertia)}")
    holding, relative = target_shortfall(sc), relative_shortfall(sc)
    sigma = initial_sigma_min(sc)
    verdict = chain_verdict(sc, simulate(sc))
    problems = 0
    for arm in sc.arms:
        if arm.holds_object:
            gap = holding[arm.name]
            reach = "target reachable" if gap == 0 else f"CANNOT reach its grasp at the target (short by {gap:.3g})"
        else:
            gap, where = relative[arm.name]
            reach = ("follows its relative motion at the start pose and at the target" if gap == 0
                     else f"CANNOT follow its relative motion {where} (short by {gap:.3g})")
        problems += gap != 0
        if sigma[arm.name] < sc.singularity.threshold:
            reach += f"; starts at a singular posture (sigma_min {sigma[arm.name]:.2g}), where the planner can stall"
        low, when = verdict.sigma_min[arm.name]
        if low < verdict.floor and sigma[arm.name] >= sc.singularity.threshold:
            reach += (f"; passes a singular posture along the plan (sigma_min {low:.2g} at t = {when:.2f} s, below "
                      f"the planner's floor {verdict.floor:g})")
        print(
            f"  {arm.name}: {arm.contact}, {arm.n_joints} joints, fixed {list(arm.fixed_joints)}, "
            f"grasp {vec(arm.grasp)}, q0 {vec(arm.q0)}; {reach}"
        )
    if verdict.held:
        print(f"  plan over {sc.duration:g} s: the closed chain holds (worst error {verdict.worst_error:.1e} m)")
    else:
        problems += 1
        print(f"  plan over {sc.duration:g} s: the closed chain OPENS by {verdict.worst_error:.2g} m at t = "
              f"{verdict.worst_time:.2f} s (tolerance {CHAIN_TOLERANCE:g} m)")
    return 1 if problems else 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise UserError("reproduce draws figures with matplotlib, which is not installed; "
                        "install the plot extra: pip install 'vd-env[plot]'") from None
    from .paper.reproduce import reproduce

    start = time.perf_counter()
    rows = reproduce(Path(args.out), law=args.law, animate_runs=not args.no_animation)
    print(f"wrote {len(rows)} cases to {args.out}/ (summary.md) in {time.perf_counter() - start:.1f} s")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from . import bench

    suites = set(bench.SUITES) if args.suite == "all" else {s.strip() for s in args.suite.split(",")}
    results, tables = bench.run(suites, seconds=args.seconds, quick=args.quick)
    md = bench.write(results, tables, args.out)
    print()
    print("\n".join(tables))
    print(f"wrote {args.out} and {md}")
    return 0


def _load_model(spec: str):
    """The saved policy ``spec`` names (a .zip or .npz), loaded by the one loader every tool uses."""
    from .policies import POLICIES
    from .policy_files import is_policy_file, load_policy, not_a_policy

    if not is_policy_file(spec):
        raise UserError(f"--policy: {not_a_policy(spec, POLICIES)}")
    try:
        return load_policy(spec)
    except ImportError as exc:  # an SB3 zip without the rl extra
        raise UserError(f"--policy {spec}: {exc}; install the rl extra: pip install 'vd-env[rl]'") from None


def cmd_render(args: argparse.Namespace) -> int:
    from .env.parallel import parallel_env
    from .policies import POLICIES, choose_action_mode, make_policy
    from .render import write_video
    from .tasks import make_task

    task = make_task(args.task)  # a shipped task's name or a task YAML
    writable_target(args.out, "--out", UserError)
    suffix = Path(args.out).suffix.lower()
    if suffix not in (".gif", ".mp4", ".png"):
        raise ValueError(f"--out must end in .gif, .mp4 or .png (one frame), got {args.out!r}")
    model = None if args.policy in POLICIES else _load_model(args.policy)
    mode = choose_action_mode(args.policy, args.action_mode, model.action_mode if model is not None else None)
    if model is not None:
        from .policy_files import task_mismatch

        if (warning := task_mismatch(model, task.name)) is not None:
            print(f"vd-env: warning: {warning}", file=sys.stderr)
    env = parallel_env(task=task, world=args.world, action_mode=mode, render_mode="rgb_array")
    if model is not None:
        from .policy_files import check_fit

        check_fit(model, env)
    policy = make_policy(args.policy, env, seed=args.seed) if model is None else model.act
    obs, _ = env.reset(seed=args.seed)
    frames = [env.render()]
    info: dict = {}
    while env.agents and (args.max_steps is None or len(frames) <= args.max_steps):
        obs, _, _, _, infos = env.step(policy(obs))
        info = next(iter(infos.values()))
        frames.append(env.render())
    env.close()
    if suffix == ".png":
        from PIL import Image

        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(frames[min(args.frame, len(frames) - 1)]).save(args.out)
    else:
        from .env.view import RENDER_FPS  # the env's metadata["render_fps"]

        write_video(frames, args.out, fps=RENDER_FPS)
    outcome = "success" if info.get("success") else ("failed" if info.get("failed") else "not finished")
    print(f"{args.task} / {args.policy} ({mode} mode): {len(frames) - 1} steps, {outcome} -> {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from .env.core import ACTION_MODES
    from .planner import LAWS
    from .policies import POLICIES
    from .worlds import WORLD_NAMES

    parser = argparse.ArgumentParser(
        prog="vd-env", description="Virtual-dynamics planner for cooperative multi-arm robots."
    )
    parser.add_argument("--version", action="version", version=f"vd-env {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    plan = sub.add_parser("plan", help="run one scenario and write every step to a .npz file")
    plan.add_argument("config", help="scenario YAML file, or a name in configs/ such as paper_fig5")
    plan.add_argument("--out", required=True, help="output .npz file")
    plan.add_argument(
        "--duration",
        type=number_arg("--duration", positive=True, maximum=MAX_SECONDS),
        help="simulated time in s (default: the config's)",
    )
    plan.add_argument(
        "--dt",
        type=number_arg("--dt", positive=True, maximum=1.0),
        help="integration step in s (default: the config's)",
    )
    plan.add_argument("--law", choices=LAWS, default="paper", help="virtual torque law (default: paper, eq. 22)")
    plan.set_defaults(func=cmd_plan)

    check = sub.add_parser("check", help="validate a scenario and show the resolved arms and reachability")
    check.add_argument("config")
    check.set_defaults(func=cmd_check)

    rep = sub.add_parser("reproduce", help="run the paper's four cases and write figures, animations and a summary")
    rep.add_argument("--out", default="reproduce", help="output folder (default: reproduce/)")
    rep.add_argument("--law", choices=LAWS, default="paper")
    rep.add_argument("--no-animation", action="store_true", help="skip the GIF animations")
    rep.set_defaults(func=cmd_reproduce)

    bench = sub.add_parser("bench", help="time the planner and the envs; planner accuracy against dt")
    bench.add_argument(
        "--out", default="bench-results/bench.json", help="JSON output (a .md table is written beside it)"
    )
    bench.add_argument(
        "--seconds",
        type=number_arg("--seconds", positive=True, maximum=MAX_BENCH_SECONDS),
        default=1.0,
        help="timing budget per figure",
    )
    bench.add_argument("--quick", action="store_true", help="short timings and one dt (a smoke run)")
    ren = sub.add_parser("render", help="play one episode of a task and write a video (.gif/.mp4) or a frame (.png)")
    ren.add_argument("task", help="task name, e.g. Carry, or a task YAML")
    ren.add_argument("--policy", default="expert",
                     help=f"{', '.join(POLICIES)}, a model .zip (baselines.train, baselines.bc) or an exported actor "
                          f".npz (baselines.benchmarl); default expert")
    ren.add_argument("--out", required=True, help="output file: .gif, .mp4 (needs imageio) or .png")
    ren.add_argument("--seed", type=whole_arg("--seed", minimum=0), default=0, help="episode seed (>= 0)")
    ren.add_argument("--world", choices=WORLD_NAMES, default=None, help="default: the task's own world")
    ren.add_argument(
        "--action-mode",
        choices=ACTION_MODES,
        default=None,
        help="default: a model's own; expert residual; zero and random absolute (no torque, random torque)",
    )
    ren.add_argument(
        "--max-steps", type=whole_arg("--max-steps", minimum=1), default=None, help="stop after this many steps"
    )
    ren.add_argument("--frame", type=whole_arg("--frame", minimum=0), default=40,
                     help="for .png: which step's frame (default 40; past the end: the last)")
    ren.set_defaults(func=cmd_render)
    bench.add_argument("--suite", default="all",
                       help="comma-separated: planner, env, physics, machine, start (default: all); the field's envs: "
                            "python -m baselines.peers")
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from .kinematics import IKError
    from .scenario import ConfigError

    try:
        return args.func(args)
    except (UserError, ConfigError, IKError, ValueError, OSError) as exc:
        print(f"vd-env: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("vd-env: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
