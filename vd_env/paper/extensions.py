"""Figures of what the project adds beyond the paper (docs/beyond-the-paper.md).

    python -m vd_env.paper.extensions --out docs/figures

* :func:`plot_point_contact_settling`: Fig. 6(b) (point contacts only) with the paper's
  ``M_c = 50`` against ``inertia: auto`` (design doc §10), both with contact springs:
  position and orientation errors and the energy over 30 s;
* :func:`plot_arrival`: arrival at a chosen time (design doc §11) on Fig. 5, position and
  orientation error against time for T = 2 s and 4 s, and the paper's autonomous dynamics.

Drawn like :mod:`vd_env.paper.reproduce`: a :class:`matplotlib.figure.Figure` on an Agg
canvas, never through ``pyplot``.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..planner import Planner
from ..planner.rollout import simulate
from ..resources import config_path
from ..scenario import load_scenario
from ..scenario.tuning import tune_inertia
from .reproduce import _new_figure, _save

#: Floor of the log axes (the tracking is exact to ~1e-10; zeros are drawn here).
ERROR_FLOOR = 1e-12


def arrival_history(T: float | None, *, scenario: str = "paper_fig5", duration: float = 8.0) -> dict:
    """Fig. 5 (or ``scenario``) with ``arrival_time = T`` (``None``: the paper's dynamics):
    ``t``, position error (m) and orientation error (rad) to the target, one sample per step."""
    sc = load_scenario(config_path(scenario))
    planner = Planner(dataclasses.replace(sc, arrival_time=T))
    state = planner.initial_state()
    n = int(round(duration / planner.dt))
    t, pos, ori = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)
    for k in range(n + 1):
        if k:
            planner.step(state, 1)
        e = planner.sense(state).pose_error[0]
        t[k], pos[k], ori[k] = state.t[0], np.hypot(e[0], e[1]), abs(e[2])
    return {"T": T, "t": t, "position_error": pos, "orientation_error": ori}


def arrival_summary(h: dict) -> dict:
    """The figures of §11 for one history: errors at T, the worst after T, and at 0.8 T."""
    t, pos, ori, T = h["t"], h["position_error"], h["orientation_error"], h["T"]
    at = int(np.argmin(abs(t - T)))
    early = int(np.argmin(abs(t - 0.8 * T)))
    return {"T": T, "position_at_T": pos[at], "orientation_at_T": ori[at], "position_after_T": pos[at:].max(),
            "orientation_after_T": ori[at:].max(), "position_at_0.8T": pos[early], "orientation_at_0.8T": ori[early]}


def plot_arrival(out_png: str | Path, times: Sequence[float] = (2.0, 4.0), *, duration: float = 8.0) -> Path:
    """The arrival-time history on Fig. 5: position and orientation error (log axes) against
    time for each T in ``times`` (vertical lines at T) and the paper's dynamics (grey)."""
    fig, (ax_p, ax_o) = _new_figure((7.0, 5.5), 2)
    paper = arrival_history(None, duration=duration)
    for ax, key in ((ax_p, "position_error"), (ax_o, "orientation_error")):
        ax.semilogy(paper["t"], np.maximum(paper[key], ERROR_FLOOR), color="0.55", ls="--", lw=1.3,
                    label="paper (no arrival time)")
    for j, T in enumerate(times):
        h = arrival_history(T, duration=duration)
        for ax, key in ((ax_p, "position_error"), (ax_o, "orientation_error")):
            ax.semilogy(h["t"], np.maximum(h[key], ERROR_FLOOR), color=f"C{j}", lw=1.6, label=f"T = {T:g} s")
            ax.axvline(T, color=f"C{j}", ls=":", lw=1.0)
    ax_p.axhline(1e-3, color="k", lw=0.8, ls="-.", label="1 mm")
    ax_o.axhline(3e-3, color="k", lw=0.8, ls="-.", label="3 mrad")
    ax_p.set_ylabel("position error (m)")
    ax_o.set_ylabel("orientation error (rad)")
    ax_o.set_xlabel("time (s)")
    for ax in (ax_p, ax_o):
        ax.set_ylim(ERROR_FLOOR / 2, 2.0)
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(loc="lower left", fontsize=8)
    ax_p.set_title("Fig. 5 with task_point.arrival_time: error to the target")
    return _save(fig, out_png)


def plot_point_contact_settling(path: str | Path, duration: float = 30.0, law: str = "contact-spring") -> Path:
    """Fig. 6(b) before (the paper's ``M_c``) and after (``inertia: auto``): errors and energy."""
    paper = load_scenario(config_path("paper_fig6b"))
    runs = {
        f"paper M_c = {paper.inertia[2]:g}": paper,
        "inertia: auto (M_c = [" + ", ".join(f"{v:.2g}" for v in tune_inertia(paper, law).inertia) + "])":
            tune_inertia(paper, law),
    }
    fig, axes = _new_figure((7.0, 7.0), 3)
    for k, (label, sc) in enumerate(runs.items()):
        traj = simulate(dataclasses.replace(sc, duration=duration), law=law)
        err = traj.pose_error
        axes[0].semilogy(traj.t, np.maximum(np.hypot(err[:, 0], err[:, 1]), 1e-12), color=f"C{k}", lw=1.5, label=label)
        axes[1].semilogy(traj.t, np.maximum(np.abs(err[:, 2]), 1e-12), color=f"C{k}", lw=1.5)
        axes[2].plot(traj.t, traj.energy / traj.energy[0], color=f"C{k}", lw=1.5)
    axes[0].axhline(0.01, color="k", ls=":", lw=0.8)
    axes[1].axhline(0.03, color="k", ls=":", lw=0.8)
    axes[0].set_ylabel("position error (m)")
    axes[1].set_ylabel("orientation error (rad)")
    axes[2].set_ylabel("energy / E(0)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, lw=0.4, alpha=0.5)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[0].set_title(f"Fig. 6(b), point contacts, {law} law: M_c of the paper and tuned")
    return _save(fig, path)


FIGURES: dict[str, Callable[[Path], Path]] = {
    "point_contact_settling.png": plot_point_contact_settling,
    "arrival_time.png": plot_arrival,
}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m vd_env.paper.extensions", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="docs/figures", help="folder for the figures (default docs/figures)")
    args = parser.parse_args(argv)
    for name, plot in FIGURES.items():
        print(plot(Path(args.out) / name))
    for T in (2.0, 4.0):
        s = arrival_summary(arrival_history(T))
        print(
            f"arrival T = {T:g} s: at T {s['position_at_T']:.2g} m / {s['orientation_at_T']:.2g} rad, after T at most "
            f"{s['position_after_T']:.2g} m / {s['orientation_after_T']:.2g} rad, at 0.8 T "
            f"{s['position_at_0.8T'] * 100:.2f} cm / {s['orientation_at_0.8T']:.3f} rad"
        )
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
