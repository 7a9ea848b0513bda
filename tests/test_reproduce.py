"""The figure/reporting module: one short paper case end to end, and the summary table."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("matplotlib")
Image = pytest.importorskip("PIL.Image")

from matplotlib.image import imread  # noqa: E402

from vd_env.paper import reproduce as rp  # noqa: E402

PNGS = ("sticks.png", "task_point.png", "lambda_arm0.png", "energy.png", "constraint_error.png")


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """reproduce() on paper_fig5 for 1 s (100 steps, 20 GIF frames), with the progress lines."""
    out = tmp_path_factory.mktemp("repro")
    lines: list[str] = []
    rows = rp.reproduce(out, cases=("paper_fig5",), duration=1.0, animate_runs=True, progress=lines.append)
    return out, rows, lines


def test_every_file_is_written(short_run):
    out, _, _ = short_run
    case = out / "paper_fig5"
    for name in (*PNGS, "motion.gif", "trajectory.npz"):
        assert (case / name).is_file(), name
        assert (case / name).stat().st_size > 1000, name
    assert (out / "summary.md").is_file()
    assert (out / "summary.json").is_file()


@pytest.mark.parametrize("name", PNGS)
def test_pngs_are_real_pictures(short_run, name):
    out, _, _ = short_run
    image = imread(out / "paper_fig5" / name)
    assert image.ndim == 3 and image.shape[2] in (3, 4)
    assert image.shape[0] > 200 and image.shape[1] > 200
    rgb = image[..., :3]
    assert rgb.std() > 0.02, "a blank picture"
    assert len(np.unique(rgb.reshape(-1, 3), axis=0)) > 20, "too few colours for a plot"


def test_gif_is_animated_at_real_time(short_run):
    out, _, _ = short_run
    with Image.open(out / "paper_fig5" / "motion.gif") as gif:
        assert gif.n_frames > 1
        # 1 s at 20 fps: 20 frames plus the final sample
        assert gif.n_frames == len(rp.animation_indices(np.arange(101) * 0.01))
        assert gif.info.get("duration") == 50
        assert min(gif.size) > 100


def test_trajectory_round_trips(short_run):
    out, _, _ = short_run
    traj = rp.Trajectory.load(out / "paper_fig5" / "trajectory.npz")
    assert traj.t.shape == (101,)
    assert traj.t[-1] == pytest.approx(1.0)


def test_summary_row_and_files(short_run):
    out, rows, lines = short_run
    assert len(rows) == 1
    row = rows[0]
    assert row["case"] == "paper_fig5" and row["name"] == "paper-fig5"
    assert row["description"]
    for key in ("final_position_error", "final_orientation_error", "worst_constraint_error", "largest_energy_rise",
                "energy_rebound", "min_sigma", "wall_time"):
        assert math.isfinite(row[key]), key
        assert row[key] >= 0.0, key
    assert row["worst_constraint_error"] < 1e-6
    assert row["min_sigma"] > 0.0
    assert row["settling_time"] > 0.0  # 1 s is too short to settle: inf
    assert isinstance(row["energy_rose"], bool)

    md = (out / "summary.md").read_text()
    table_rows = [line for line in md.splitlines() if line.startswith("| paper_fig5 |")]
    assert len(table_rows) == 1
    assert table_rows[0].count("|") == len(rp._COLUMNS) + 1

    (saved,) = json.loads((out / "summary.json").read_text())
    assert saved["case"] == "paper_fig5"
    assert saved["final_position_error"] == pytest.approx(row["final_position_error"])

    assert lines[0].startswith("[1/1] paper_fig5: simulating 1.0 s (100 steps")
    assert any("figures" in line for line in lines) and any("animation" in line for line in lines)
    assert any(line.startswith("[1/1] paper_fig5: done in") for line in lines)


def test_markdown_table_formatting():
    row = {
        "case": "demo",
        "name": "demo-name",
        "description": "",
        "final_position_error": 0.0123456,
        "final_orientation_error": 1.5e-4,
        "settling_time": float("inf"),
        "worst_constraint_error": 4.7e-8,
        "energy_rose": True,
        "largest_energy_rise": 1.8e-3,
        "min_sigma": 0.2043,
    }
    settled = {**row, "case": "calm", "description": "a | b", "settling_time": 6.02, "energy_rose": False}
    lines = rp.markdown_table([row, settled]).splitlines()
    assert lines[0].startswith("| case | description |") and lines[1].startswith("|---|")
    assert len(lines) == 4
    cells = [c.strip() for c in lines[2].strip("|").split("|")]
    assert cells == [
        "demo",
        "demo-name",
        "0.0123",
        "0.00015",
        "never",
        "4.70e-08",
        "yes (largest step +1.80e-03 of E(0))",
        "0.204",
    ]
    calm = lines[3]
    assert "| 6.02 |" in calm and "| no |" in calm and "a \\| b" in calm


def test_missing_matplotlib_says_how_to_install(monkeypatch, tmp_path):
    monkeypatch.setattr(rp, "_MATPLOTLIB_MISSING", ImportError("No module named 'matplotlib'"))
    with pytest.raises(ImportError, match=r'pip install -e "\.\[plot\]"'):
        rp.reproduce(tmp_path, cases=("paper_fig5",), duration=0.1, progress=None)
    assert not any(tmp_path.iterdir())
