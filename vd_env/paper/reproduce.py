"""Reproduce the paper's Figs. 5 and 6: stick pictures, time histories, an animation, a table.

:func:`reproduce` runs each case (a config in ``configs/``), saves the trajectory and writes,
per case, into ``out_dir/<case>/``:

* ``sticks.png``           stick pictures at several instants (Fig. 5a style);
* ``task_point.png``       x, y, phi of the task point against time, targets dashed (Fig. 5b);
* ``lambda_arm0.png``      the virtual interaction force/moment of the first arm (Fig. 5c);
* ``energy.png``           the energy function, with any rise marked;
* ``constraint_error.png`` the closed-chain error on a log axis;
* ``motion.gif``           the motion at real time, with the interaction forces as arrows;
* ``trajectory.npz``       every recorded array (:meth:`Trajectory.save`);

and ``out_dir/summary.md`` / ``summary.json``, one row per case (:func:`markdown_table`).

Figures are drawn on :class:`matplotlib.figure.Figure` objects with an Agg canvas, never
through ``pyplot``: nothing here changes the global backend or leaves figures open.
Matplotlib is only needed for the drawing; without it, the plotting functions raise an
:class:`ImportError` saying how to install it.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import yaml

from ..geometry import box_corners
from ..kinematics import joint_positions
from ..planner.rollout import Trajectory, simulate
from ..resources import PAPER_CASES, config_path
from ..scenario import Scenario, load_scenario
from .metrics import ENERGY_RISE_TOLERANCE, summarize

try:  # the plot extra; none of these imports pyplot or selects a backend
    from matplotlib.animation import PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon
except ImportError as _exc:  # pragma: no cover - exercised by monkeypatching in the tests
    _MATPLOTLIB_MISSING: ImportError | None = _exc
else:
    _MATPLOTLIB_MISSING = None

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: Length of a force arrow in the animation per newton of ``lambda`` (m/N).
FORCE_ARROW_SCALE = 0.004
#: Floor of the log axis of the constraint-error plot (exact zeros are drawn here).
LOG_FLOOR = 1e-16
#: Default number of stick pictures.
N_STICKS = 6
#: File names written per case besides the figures of :func:`write_figures`.
ANIMATION_FILE = "motion.gif"
TRAJECTORY_FILE = "trajectory.npz"

_DPI = 120
_OBJECT_COLOR = "0.25"
_TRAIL_COLOR = "tab:red"


# ----------------------------------------------------------------------------- matplotlib
def _require_matplotlib() -> None:
    """Raise a helpful :class:`ImportError` when matplotlib is not installed."""
    if _MATPLOTLIB_MISSING is not None:
        raise ImportError(
            f"vd_env.reproduce needs matplotlib ({_MATPLOTLIB_MISSING}); "
            'install the plot extra: pip install -e ".[plot]"'
        ) from _MATPLOTLIB_MISSING


#: matplotlib's layout engines (None: a fixed layout)
FigureLayout = Literal["constrained", "compressed", "tight"] | None


def _new_figure(figsize: tuple[float, float], nrows: int = 1, *, layout: FigureLayout = "constrained"):
    """A figure with an Agg canvas (no pyplot, no global backend) and its ``nrows`` axes (shared x)."""
    _require_matplotlib()
    fig = Figure(figsize=figsize, layout=layout)
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, axes


def _save(fig, path: str | Path, dpi: int = _DPI) -> Path:
    """Write ``fig`` to ``path`` (folders created) and release its memory."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    fig.clear()
    return path


# ----------------------------------------------------------------------------- scene drawing
def _arm_points(scenario: Scenario, traj: Trajectory, k: int) -> list[np.ndarray]:
    """Base, joints and end point of every arm at sample ``k`` (the NaN padding dropped)."""
    return [
        joint_positions(arm.base, np.asarray(arm.links), traj.q[k, i, : arm.n_joints])
        for i, arm in enumerate(scenario.arms)
    ]


def _arm_label(scenario: Scenario, i: int) -> str:
    arm = scenario.arms[i]
    fixed = f", joints {list(arm.fixed_joints)} fixed" if arm.fixed_joints else ""
    return f"{arm.name} ({arm.contact}{fixed})"


def _scene_limits(
    scenario: Scenario, traj: Trajectory, margin: float = 0.08
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Axis limits holding every arm, the object and the target over the whole run."""
    samples = np.unique(np.append(np.arange(0, len(traj.t), max(1, len(traj.t) // 50)), len(traj.t) - 1))
    points = [p for k in samples for p in _arm_points(scenario, traj, int(k))]
    points += [box_corners(traj.target, scenario.object_size), box_corners(traj.task_pose[0], scenario.object_size)]
    allp = np.concatenate(points)
    lo, hi = np.nanmin(allp, axis=0) - margin, np.nanmax(allp, axis=0) + margin
    return (float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1]))


def _scene_figure(scenario: Scenario, traj: Trajectory, width: float, extra_height: float, *, layout: FigureLayout):
    """A figure whose one axes frames the whole run in metres at equal aspect.

    The figure's height follows the scene's aspect ratio (plus ``extra_height`` inches for
    the title and labels), so the scene fills the picture.
    """
    (x0, x1), (y0, y1) = _scene_limits(scenario, traj)
    fig, (ax,) = _new_figure((width, 0.8 * width * (y1 - y0) / (x1 - x0) + extra_height), layout=layout)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.4, alpha=0.4)
    return fig, ax


def draw_target(ax: Axes, scenario: Scenario, target) -> list:
    """The target pose as a dashed ghost of the object, with its centre marked; returns the artists."""
    ghost = Polygon(box_corners(target, scenario.object_size), closed=True, fill=False, ls="--", lw=1.2,
                    ec="0.35", zorder=2.7, label="target pose")
    ax.add_patch(ghost)
    return [ghost, *ax.plot(target[0], target[1], "+", color="0.35", ms=8, zorder=2.7)]


def draw_trail(ax: Axes, traj: Trajectory, k: int | None = None) -> list:
    """The task point's path from the start up to sample ``k`` (the whole run by default)."""
    end = len(traj.t) if k is None else k + 1
    return ax.plot(traj.task_pose[:end, 0], traj.task_pose[:end, 1], color=_TRAIL_COLOR, lw=1.2, zorder=2,
                   label="task point path")


def draw_instant(
    ax: Axes,
    scenario: Scenario,
    traj: Trajectory,
    k: int,
    *,
    alpha: float = 1.0,
    lw: float = 2.2,
    label: bool = True,
    forces: bool = False,
) -> list:
    """Draw sample ``k``: every arm as a polyline with joint dots and a base marker, and the object.

    Args:
        alpha, lw: opacity and line width (earlier instants of a stick picture are fainter);
            ``alpha == 1`` also fills the object.
        label: give the artists legend labels (only one instant should).
        forces: also draw ``lambda``'s force part at each end point as an arrow
            (:data:`FORCE_ARROW_SCALE` m per N).

    Returns:
        The artists drawn, so an animation can remove them before the next frame.
    """
    artists: list = []
    for i, pts in enumerate(_arm_points(scenario, traj, k)):
        color = f"C{i}"
        artists += ax.plot(pts[:, 0], pts[:, 1], "-", color=color, lw=lw, alpha=alpha, zorder=3,
                           solid_capstyle="round", label=_arm_label(scenario, i) if label else None)
        artists += ax.plot(pts[1:-1, 0], pts[1:-1, 1], "o", color=color, ms=lw + 1.2, mec="white", mew=0.5,
                           alpha=alpha, zorder=4)
        artists += ax.plot(pts[-1, 0], pts[-1, 1], "o", color=color, ms=lw + 0.6, alpha=alpha, zorder=4)
        artists += ax.plot(pts[0, 0], pts[0, 1], "s", color="k", ms=7, zorder=4)
    solid = alpha >= 1.0
    box = Polygon(box_corners(traj.task_pose[k], scenario.object_size), closed=True, lw=max(lw * 0.6, 0.8),
                  ec=_OBJECT_COLOR, fc="0.82" if solid else "none", alpha=alpha, zorder=2.5 if solid else 2,
                  label="object" if label else None)
    ax.add_patch(box)
    artists.append(box)
    artists += ax.plot(traj.task_pose[k, 0], traj.task_pose[k, 1], ".", color=_OBJECT_COLOR, ms=4, alpha=alpha,
                       zorder=3)
    if forces:
        tips = traj.end_pose[k, :, :2]
        arrows = FORCE_ARROW_SCALE * traj.lam[k, :, :2]
        artists.append(ax.quiver(tips[:, 0], tips[:, 1], arrows[:, 0], arrows[:, 1], angles="xy", scale_units="xy",
                                 scale=1.0, color="k", width=0.006, zorder=5))
    return artists


def stick_times(t: np.ndarray, n: int = N_STICKS) -> np.ndarray:
    """``n`` instants from the start to the end of the run, quadratically spaced.

    The task point moves mostly in the first seconds and then creeps to the target, so
    evenly spaced instants would pile up on the final pose; ``t_end * s**2`` for evenly
    spaced ``s`` puts more pictures where the motion is (0, 0.4, 1.6, 3.6, 6.4, 10 s for a
    10 s run) and still ends at the final state.
    """
    return t[0] + (t[-1] - t[0]) * np.linspace(0.0, 1.0, n) ** 2


def _sample_indices(traj: Trajectory, times: Iterable[float]) -> list[int]:
    """Indices of the samples nearest to ``times`` (clipped to the run, duplicates dropped)."""
    idx = [int(np.argmin(np.abs(traj.t - t))) for t in times]
    return sorted(set(idx))


# ----------------------------------------------------------------------------- figures
def plot_sticks(scenario: Scenario, traj: Trajectory, path: str | Path, times: Sequence[float] | None = None) -> Path:
    """Stick pictures (the paper's Fig. 5a): the arms and the object at several instants.

    Earlier instants are fainter and thinner, the last one is solid; the target pose is a
    dashed ghost and the task point's path a line.  ``times`` defaults to :func:`stick_times`.
    """
    indices = _sample_indices(traj, stick_times(traj.t) if times is None else times)
    fig, ax = _scene_figure(scenario, traj, 7.5, 1.0, layout="constrained")
    draw_target(ax, scenario, traj.target)
    draw_trail(ax, traj)
    for n, k in enumerate(indices):
        frac = (n + 1) / len(indices)
        last = n == len(indices) - 1
        draw_instant(ax, scenario, traj, k, alpha=1.0 if last else 0.15 + 0.5 * frac, lw=1.0 + 1.4 * frac, label=last)
    stamps = ", ".join(f"{traj.t[k]:.1f}" for k in indices)
    ax.set_title(f"{scenario.name}: stick pictures at t = {stamps} s")
    ax.legend(loc="best", fontsize=8, framealpha=0.85)
    return _save(fig, path)


def plot_task_point(traj: Trajectory, path: str | Path, name: str) -> Path:
    """x, y and phi of the task point against time, targets dashed (the paper's Fig. 5b)."""
    fig, axes = _new_figure((7.0, 6.0), 3)
    for ax, j, label in zip(axes, range(3), ("x (m)", "y (m)", "phi (rad)"), strict=True):
        ax.plot(traj.t, traj.task_pose[:, j], color="C0", lw=1.6, label="task point")
        ax.axhline(traj.target[j], color="k", ls="--", lw=1.0, label="target")
        ax.set_ylabel(label)
        ax.grid(True, lw=0.4, alpha=0.5)
    axes[0].legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(f"{name}: task point")
    return _save(fig, path)


def plot_lambda(traj: Trajectory, path: str | Path, name: str, arm: int = 0, arm_name: str | None = None) -> Path:
    """The virtual interaction force/moment ``lambda`` of one arm against time (the paper's Fig. 5c)."""
    arm_name = arm_name or f"arm {arm}"
    fig, (ax,) = _new_figure((7.0, 4.0))
    for j, label in enumerate(("f_x (N)", "f_y (N)", "moment (N m)")):
        ax.plot(traj.t, traj.lam[:, arm, j], lw=1.5, label=label)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("lambda (N, N m)")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=8)
    ax.set_title(f"{name}: interaction force/moment on {arm_name}")
    return _save(fig, path)


def energy_rises(energy: np.ndarray, tolerance: float = ENERGY_RISE_TOLERANCE) -> np.ndarray:
    """Indices ``k`` where ``energy[k] - energy[k-1]`` exceeds ``tolerance * |energy[0]|``."""
    energy = np.asarray(energy, dtype=float)
    return np.nonzero(np.diff(energy) > tolerance * abs(float(energy[0])))[0] + 1


def energy_rebound(energy: np.ndarray) -> float:
    """Largest climb of the energy above its lowest value so far, relative to ``|energy[0]|``.

    :func:`~vd_env.paper.metrics.largest_energy_rise` reports the largest single-step rise; a slow
    climb over many steps shows up here instead (0 for a monotone decrease).
    """
    energy = np.asarray(energy, dtype=float)
    return float(np.max(energy - np.minimum.accumulate(energy)) / max(abs(float(energy[0])), 1e-300))


def plot_energy(traj: Trajectory, path: str | Path, name: str) -> Path:
    """The energy function against time (linear and log axes), with the steps where it rose marked.

    The paper's ``H`` is drawn too when it differs from the law's energy.
    """
    rises = energy_rises(traj.energy)
    differs = not np.allclose(traj.paper_energy, traj.energy, rtol=1e-12, atol=0.0)
    fig, axes = _new_figure((7.0, 5.5), 2)
    for ax, log in zip(axes, (False, True), strict=True):
        floor = LOG_FLOOR * abs(float(traj.energy[0])) if log else -np.inf
        ax.plot(traj.t, np.maximum(traj.energy, floor), color="C0", lw=1.6, label="energy of the law")
        if differs:
            ax.plot(traj.t, np.maximum(traj.paper_energy, floor), color="C2", lw=1.2, ls="--",
                    label="paper's H (eqs. 24-28)")
        if len(rises):
            ax.plot(traj.t[rises], np.maximum(traj.energy[rises], floor), "v", color="tab:red", ms=3,
                    label=f"rose ({len(rises)} steps)")
        ax.set_yscale("log" if log else "linear")
        ax.set_ylabel("energy (J)" + (", log" if log else ""))
        ax.grid(True, which="both" if log else "major", lw=0.4, alpha=0.4)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time (s)")
    if len(rises):
        step = float(np.max(np.diff(traj.energy)[rises - 1]) / abs(traj.energy[0]))
        verdict = f"rose: largest step +{step:.2e}, overall +{energy_rebound(traj.energy):.2e} of E(0)"
    else:
        verdict = "never rose"
    axes[0].set_title(f"{name}: energy ({verdict})")
    return _save(fig, path)


def plot_constraint_error(traj: Trajectory, path: str | Path, name: str) -> Path:
    """The closed-chain error (largest end-point-to-object distance) on a log axis."""
    fig, (ax,) = _new_figure((7.0, 4.0))
    ax.semilogy(traj.t, np.maximum(traj.constraint_error, LOG_FLOOR), color="C3", lw=1.4)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("constraint error (m)")
    ax.grid(True, which="both", lw=0.4, alpha=0.4)
    ax.set_title(f"{name}: closed-chain error (worst {np.max(traj.constraint_error):.2e} m)")
    return _save(fig, path)


# ----------------------------------------------------------------------------- animation
def animation_indices(t: np.ndarray, fps: float = 20.0, speed: float = 1.0) -> np.ndarray:
    """Samples shown by a GIF at ``fps`` frames/s playing ``speed`` times real time (last sample included)."""
    frame_times = np.arange(t[0], t[-1], speed / fps)
    idx = np.unique(np.clip(np.searchsorted(t, frame_times), 0, len(t) - 1))
    return idx if idx[-1] == len(t) - 1 else np.append(idx, len(t) - 1)


def animate(
    scenario: Scenario,
    traj: Trajectory,
    path: str | Path,
    fps: int = 20,
    speed: float = 1.0,
    *,
    dpi: int = 80,
) -> Path:
    """An animated GIF of the motion, drawn like the stick pictures, with the forces as arrows.

    Frames are sampled from ``traj.t`` so the GIF plays at ``speed`` times real time.  The
    axes, the target and the caption are drawn once; each frame replaces only what
    :func:`draw_instant` and :func:`draw_trail` drew for the previous one.
    """
    # A fixed layout: a layout engine would be re-run at every frame, the slowest part by far.
    fig, ax = _scene_figure(scenario, traj, 5.0, 1.0, layout=None)
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.17, top=0.93)
    draw_target(ax, scenario, traj.target)
    ax.set_title(scenario.name, fontsize=10)
    fig.text(0.5, 0.01, f"arrows: force of lambda on each end point ({FORCE_ARROW_SCALE * 1000:g} mm per N)",
             ha="center", va="bottom", fontsize=7, color="0.3")
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9, family="monospace")

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = PillowWriter(fps=fps)
    moving: list = []
    with writer.saving(fig, str(path), dpi):
        for k in animation_indices(traj.t, fps, speed):
            for artist in moving:
                artist.remove()
            moving = draw_trail(ax, traj, int(k)) + draw_instant(ax, scenario, traj, int(k), forces=True)
            clock.set_text(f"t = {traj.t[k]:5.2f} s")
            writer.grab_frame()
    fig.clear()
    return path


# ----------------------------------------------------------------------------- summary
_COLUMNS = (
    "case",
    "description",
    "final position error (m)",
    "final orientation error (rad)",
    "settling time (s)",
    "worst closed-chain error (m)",
    "energy ever rose",
    "smallest sigma_min",
)


def _format_row(row: dict) -> list[str]:
    settle = row["settling_time"]
    rose = "no"
    if row["energy_rose"]:
        rebound = row.get("energy_rebound")
        overall = "" if rebound is None else f", overall +{rebound:.2e}"
        rose = f"yes (largest step +{row['largest_energy_rise']:.2e}{overall} of E(0))"
    text = str(row.get("description") or row.get("name", "")).replace("|", "\\|")
    return [
        str(row["case"]),
        text,
        f"{row['final_position_error']:.3g}",
        f"{row['final_orientation_error']:.3g}",
        "never" if math.isinf(settle) else f"{settle:.2f}",
        f"{row['worst_constraint_error']:.2e}",
        rose,
        f"{row['min_sigma']:.3g}",
    ]


def markdown_table(rows: Sequence[dict]) -> str:
    """A Markdown table of summary rows (as returned by :func:`reproduce`), one line per case.

    Each row needs ``case``, ``description`` (or ``name``) and the fields of
    :class:`~vd_env.paper.metrics.RunSummary` (``energy_rebound`` is optional); an infinite
    settling time prints as "never".
    """
    lines = ["| " + " | ".join(_COLUMNS) + " |", "|" + "|".join("---" for _ in _COLUMNS) + "|"]
    lines += ["| " + " | ".join(_format_row(row)) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _json_safe(value):
    """Non-finite floats become ``None`` so the JSON file is standard."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _description(path: Path) -> str:
    """The optional ``description`` line of a scenario file (the Scenario does not keep it)."""
    raw = yaml.safe_load(path.read_text()) or {}
    return str(raw.get("description", "")) if isinstance(raw, dict) else ""


# ----------------------------------------------------------------------------- driver
def write_figures(scenario: Scenario, traj: Trajectory, folder: str | Path) -> list[Path]:
    """All the still figures of one run into ``folder``; returns their paths."""
    folder = Path(folder)
    arm0 = scenario.arms[0].name
    return [
        plot_sticks(scenario, traj, folder / "sticks.png"),
        plot_task_point(traj, folder / "task_point.png", scenario.name),
        plot_lambda(traj, folder / "lambda_arm0.png", scenario.name, arm=0, arm_name=arm0),
        plot_energy(traj, folder / "energy.png", scenario.name),
        plot_constraint_error(traj, folder / "constraint_error.png", scenario.name),
    ]


def reproduce(
    out_dir: str | Path,
    cases: Sequence[str] = PAPER_CASES,
    *,
    law: str = "paper",
    duration: float | None = None,
    dt: float | None = None,
    animate_runs: bool = True,
    progress: Callable[[str], None] | None = print,
) -> list[dict]:
    """Run ``cases`` and write their trajectories, figures, animations and a summary table.

    Args:
        out_dir: output folder; each case gets ``out_dir/<case>/``.
        cases: config names or paths (see :func:`~vd_env.resources.config_path`).
        law, duration, dt: passed to :func:`~vd_env.planner.rollout.simulate`.
        animate_runs: also write ``motion.gif`` (the slowest part).
        progress: called with one line of text per stage (``None`` for silence).

    Returns:
        One dict per case: ``case``, ``name``, ``description``, the run settings, the fields
        of :class:`~vd_env.paper.metrics.RunSummary`, ``wall_time`` (s) and ``folder``.
    """
    _require_matplotlib()
    say = progress or (lambda _line: None)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    start_all = time.perf_counter()
    for n, case in enumerate(cases, 1):
        rows.append(_reproduce_case(out_dir, case, f"[{n}/{len(cases)}] {Path(case).stem}", say,
                                    law=law, duration=duration, dt=dt, animate_runs=animate_runs))
    (out_dir / "summary.md").write_text(
        f"# Reproduction of Tsuji et al., Figs. 5 and 6 (law: {law})\n\n" + markdown_table(rows)
    )
    (out_dir / "summary.json").write_text(
        json.dumps([{k: _json_safe(v) for k, v in row.items()} for row in rows], indent=2, allow_nan=False) + "\n"
    )
    say(f"all {len(rows)} case(s) done in {time.perf_counter() - start_all:.1f} s; summary in {out_dir / 'summary.md'}")
    return rows


def _reproduce_case(
    out_dir: Path,
    case: str,
    tag: str,
    say: Callable[[str], None],
    *,
    law: str,
    duration: float | None,
    dt: float | None,
    animate_runs: bool,
) -> dict:
    """Simulate one case and write its files; return its summary row."""
    t0 = time.perf_counter()
    path = config_path(case)
    scenario = load_scenario(path)
    folder = out_dir / Path(case).stem
    folder.mkdir(parents=True, exist_ok=True)
    run_duration = float(scenario.duration if duration is None else duration)
    run_dt = float(scenario.dt if dt is None else dt)
    say(f"{tag}: simulating {run_duration:.1f} s ({int(round(run_duration / run_dt))} steps, law {law})...")
    traj = simulate(scenario, duration=run_duration, dt=dt, law=law)
    traj.save(folder / TRAJECTORY_FILE, case=str(case), name=scenario.name, law=law)
    say(f"{tag}: figures...")
    write_figures(scenario, traj, folder)
    if animate_runs:
        say(f"{tag}: animation...")
        animate(scenario, traj, folder / ANIMATION_FILE)
    wall = time.perf_counter() - t0
    say(f"{tag}: done in {wall:.1f} s")
    return {
        "case": Path(case).stem,
        "name": scenario.name,
        "description": _description(path),
        "law": law,
        "duration": run_duration,
        "dt": run_dt,
        **summarize(traj).as_dict(),
        "energy_rebound": energy_rebound(traj.energy),
        "wall_time": wall,
        "folder": str(folder),
    }
