"""Tests of the pygame-ce renderer (vd_env.render): frames, mapping, robustness, video output."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
pytest.importorskip("pygame")

from vd_env.render import (  # noqa: E402
    BACKGROUND,
    OBJECT_FILL,
    ArmDrawing,
    Renderer,
    SceneDrawing,
    auto_view,
    write_video,
)

VIEW = (-1.0, 1.0, -1.0, 1.0)
SIZE = 160  # small frames keep the tests fast


def _arm(base, angles, *, contact="rigid", locked=None, lam=(20.0, -10.0, 1.0), **kw) -> ArmDrawing:
    pts = [np.asarray(base, dtype=float)]
    a = 0.0
    for da in angles:
        a += da
        pts.append(pts[-1] + 0.25 * np.array([np.cos(a), np.sin(a)]))
    m = len(angles)
    return ArmDrawing(
        joints=np.array(pts),
        contact=contact,
        locked=np.zeros(m, bool) if locked is None else np.asarray(locked, bool),
        lam=np.asarray(lam, dtype=float),
        **kw,
    )


def _scene(obj=(0.0, 0.0, 0.0), *, arms=None, **kw) -> SceneDrawing:
    if arms is None:
        arms = [_arm((-0.8, -0.6), [0.9, -0.4, -0.3]), _arm((0.8, -0.6), [2.2, 0.4, 0.3], contact="point")]
    kw.setdefault("trail", np.stack([np.linspace(-0.3, 0.0, 10), np.linspace(-0.2, 0.0, 10)], axis=1))
    return SceneDrawing(
        arms=arms,
        object_pose=np.asarray(obj, dtype=float),
        object_size=(0.3, 0.2),
        target_pose=np.array([0.4, 0.4, 0.3]),
        **kw,
    )


@pytest.fixture
def renderer():
    r = Renderer("rgb_array", width=SIZE, height=SIZE, view=VIEW)
    yield r
    r.close()


def _pixel(frame: np.ndarray, x: float, y: float) -> np.ndarray:
    """Frame pixel at world (x, y) for VIEW on a SIZE x SIZE frame (y up)."""
    col = int((x - VIEW[0]) / (VIEW[1] - VIEW[0]) * SIZE)
    row = int((VIEW[3] - y) / (VIEW[3] - VIEW[2]) * SIZE)
    return frame[row, col]


def test_frame_shape_dtype_and_not_blank(renderer):
    frame = renderer.render(_scene(text=["t = 0.00 s", "hello"]))
    assert frame.shape == (SIZE, SIZE, 3) and frame.dtype == np.uint8
    assert frame.flags["C_CONTIGUOUS"]
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 10  # arms, object, grid, text...


def test_non_square_frame_shape():
    r = Renderer("rgb_array", width=200, height=120, view=VIEW)
    try:
        frame = r.render(_scene())
        assert frame.shape == (120, 200, 3)
        # Square pixels: one world metre spans the same number of pixels along x and y.
        assert np.allclose(np.diff(r.to_pixels(np.array([[0.0, 0.0], [1.0, 1.0]])), axis=0).ravel() * [1, -1], 60.0)
    finally:
        r.close()


def test_frame_changes_when_object_moves(renderer):
    a = renderer.render(_scene((0.0, 0.0, 0.0), arms=[]))
    b = renderer.render(_scene((0.3, -0.2, 0.7), arms=[]))
    assert np.any(a != b)
    c = renderer.render(_scene((0.0, 0.0, 0.0), arms=[]))
    assert np.array_equal(a, c)  # deterministic


def test_object_pixels_where_expected_and_y_up(renderer):
    frame = renderer.render(_scene((0.5, 0.5, 0.0), arms=[], trail=np.zeros((0, 2))))
    # Off the heading line and the centre dot, inside the box.
    assert np.array_equal(_pixel(frame, 0.45, 0.55), OBJECT_FILL)
    assert not np.array_equal(_pixel(frame, -0.5, -0.5), OBJECT_FILL)
    mask = np.all(frame == OBJECT_FILL, axis=2)
    rows, cols = np.nonzero(mask)
    assert rows.size > 50
    assert rows.max() < SIZE // 2  # +y is the upper half of the image
    assert cols.min() > SIZE // 2  # +x is the right half
    frame2 = renderer.render(_scene((0.5, -0.5, 0.0), arms=[], trail=np.zeros((0, 2))))
    rows2, _ = np.nonzero(np.all(frame2 == OBJECT_FILL, axis=2))
    assert rows2.min() > SIZE // 2
    # Far from everything the background shows.
    assert np.array_equal(_pixel(frame, -0.93, -0.07), BACKGROUND)


def test_locked_joints_broken_grasps_and_odd_inputs(renderer):
    arms = [
        _arm((-0.8, -0.6), [0.9, -0.4, -0.3], locked=[True, False, True], grip_load=0.5, name="left"),
        _arm((0.8, -0.6), [2.2, 0.4, 0.3], contact="friction", grasp_ok=False, grip_load=3.0),
        _arm((0.0, 0.9), [-1.6, 0.2], contact="relative", lam=(1e6, 1e6, -50.0), grip_load=float("inf")),
        _arm((0.0, -0.9), [1.5], contact="mystery", lam=(np.nan, 0.0, np.nan)),
        ArmDrawing(joints=np.full((3, 2), np.nan), contact="point", locked=np.zeros(2, bool), lam=np.zeros(3)),
    ]
    scene = _scene(
        arms=arms,
        obstacles=[np.array([[-0.9, 0.6], [-0.6, 0.6], [-0.7, 0.9]])],
        contacts=np.array([[0.1, 0.1], [-0.1, 0.0]]),
        text=["locked", ""],
    )
    frame = renderer.render(scene)
    assert frame.shape == (SIZE, SIZE, 3)
    # locked[k] is the joint at joints[k] (joint 0 sits on the base): red squares there, a ring elsewhere.
    red = (215, 30, 30)
    assert tuple(_pixel(frame, *arms[0].joints[0])) == red
    assert tuple(_pixel(frame, *arms[0].joints[2])) == red
    assert tuple(_pixel(frame, *arms[0].joints[1])) != red
    # Degenerate scene pieces do not crash either.
    renderer.render(_scene(obj=(np.nan, 0.0, 0.0), arms=[], trail=np.zeros((0, 2)), contacts=np.zeros((0, 2))))


def test_render_after_close_reinitialises(renderer):
    a = renderer.render(_scene())
    renderer.close()
    renderer.close()  # idempotent
    b = renderer.render(_scene())
    assert np.array_equal(a, b)


def test_auto_view_used_when_view_is_none():
    r = Renderer("rgb_array", width=SIZE, height=SIZE)
    try:
        r.render(_scene())
        xmin, xmax, ymin, ymax = r.view
        assert xmax - xmin == pytest.approx(ymax - ymin)
        assert xmin < -0.8 and xmax > 0.8  # contains the bases
    finally:
        r.close()


def test_bad_arguments():
    with pytest.raises(ValueError, match="human.*rgb_array"):
        Renderer("ansi")
    with pytest.raises(ValueError, match="view"):
        Renderer("rgb_array", view=(1.0, -1.0, 0.0, 1.0))


def test_human_mode_headless(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    import pygame

    r = Renderer("human", width=SIZE, height=SIZE, view=VIEW, fps=1000)
    try:
        assert r.render(_scene()) is None
        pygame.event.post(pygame.event.Event(pygame.QUIT))
        assert r.render(_scene()) is None
        assert r.quit_requested
        assert r.render(_scene()) is None  # re-opens
    finally:
        r.close()
        r.close()


def test_auto_view_contains_points_and_is_square():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(50, 2)) * [3.0, 0.5] + [1.0, -2.0]
    xmin, xmax, ymin, ymax = auto_view(pts, margin=0.1)
    assert xmax - xmin == pytest.approx(ymax - ymin)
    assert np.all((pts[:, 0] > xmin) & (pts[:, 0] < xmax) & (pts[:, 1] > ymin) & (pts[:, 1] < ymax))
    v = auto_view(np.array([[0.5, 0.5]]))  # a single point still gives a proper view
    assert v[1] > v[0] and v[3] > v[2]
    with pytest.raises(ValueError):
        auto_view(np.zeros((0, 2)))
    with pytest.raises(ValueError):
        auto_view(np.zeros((3, 3)))


def test_write_video_gif_and_suffixes(tmp_path, renderer):
    from PIL import Image

    frames = [renderer.render(_scene((0.1 * k - 0.2, 0.0, 0.2 * k), arms=[])) for k in range(4)]
    path = write_video(frames, tmp_path / "sub" / "clip.gif", fps=10)
    assert path.exists()
    with Image.open(path) as im:
        assert im.n_frames == 4
        assert im.size == (SIZE, SIZE)
    with pytest.raises(ValueError, match=r"\.gif.*\.mp4"):
        write_video(frames, tmp_path / "clip.avi", fps=10)
    with pytest.raises(ValueError):
        write_video([], tmp_path / "empty.gif", fps=10)


def test_write_video_mp4_needs_imageio(tmp_path, renderer):
    frames = [renderer.render(_scene())]
    try:
        import imageio  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="imageio"):
            write_video(frames, tmp_path / "clip.mp4", fps=10)
    else:  # pragma: no cover - only where imageio is installed
        pytest.importorskip("imageio_ffmpeg")
        assert write_video(frames * 2, tmp_path / "clip.mp4", fps=10).exists()


def test_import_without_pygame_is_lazy():
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['pygame'] = None\n"
        "import vd_env.render as r\n"
        "try:\n    r.Renderer('rgb_array')\nexcept ImportError as e:\n    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "pygame-ce" in out and "pip install" in out
