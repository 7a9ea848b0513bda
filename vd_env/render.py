"""A small, self-contained pygame-ce renderer for the planar multi-arm scenes.

The renderer draws one :class:`SceneDrawing` per call, top view, world y axis up:

* a light background with a faint metric grid (1, 2 or 5 x 10^k metres, about ten lines
  across the view) and slightly darker world axes through the origin;
* obstacles as filled grey polygons with a dark outline;
* the target pose as a translucent "ghost" box with an outline and a short line along the
  target's body x axis, so its orientation is visible;
* the trail of the task point as a polyline that fades from the background colour (oldest)
  to dark blue (newest);
* the object as a filled, rotated box (golden) with a dark outline, a centre dot and a line
  along its body x axis;
* each arm in its own colour from a fixed palette: a dark base plate (triangle on a
  rectangle) at the base, thick anti-aliased links, round joints (white ring), and a locked
  joint as a red square; the arm's ``name`` (if any) is written next to its base;
* the grasp marker at the end point, shaped by the contact type (rigid: square,
  point: circle, relative: diamond, friction: triangle) and coloured green -> yellow -> red by
  ``grip_load`` (>= 1 is full red); a broken grasp (``grasp_ok=False``) is an open grey
  circle and gets no force arrow;
* the force part of ``lam`` as an arrow from the end point (``force_scale`` metres per
  newton, with an arrow head; very long arrows are clipped to 40 % of the view), and the
  moment as a small arc around the end point whose sweep is ``moment_scale`` radians per
  N m (counter-clockwise for a positive moment, with a tip);
* physics contact points as small dark-red dots;
* HUD text lines, top-left, on a translucent white panel.

Modes: ``"rgb_array"`` draws off-screen (the SDL video driver defaults to ``dummy``, so it
works headless) and returns a ``uint8`` array of shape ``(height, width, 3)``;
``"human"`` opens a window, pumps its events, ticks a clock at ``fps`` and returns ``None``.

pygame is imported lazily, so ``import vd_env.render`` works without it; the first
:class:`Renderer` raises :class:`ImportError` with the install hint
(``pip install "vd-env[render]"``, which installs ``pygame-ce``) if pygame is missing.

After :meth:`Renderer.close`, calling :meth:`Renderer.render` again transparently
re-initialises pygame (and, in human mode, re-opens the window). ``close`` is idempotent.
If the user closes the human window, the renderer closes itself and sets
:attr:`Renderer.quit_requested`; the next ``render`` opens a new window.

:func:`auto_view` chooses a square view around a set of points; :func:`write_video`
writes frames to ``.gif`` (Pillow) or ``.mp4`` (imageio + imageio-ffmpeg).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .geometry import box_corners

__all__ = [
    "ArmDrawing",
    "SceneDrawing",
    "Renderer",
    "auto_view",
    "write_video",
    "ARM_PALETTE",
]

_INSTALL_HINT = (
    'pygame-ce is required for rendering: pip install "vd-env[render]" (installs pygame-ce; do not install `pygame`)'
)

# Colours (RGB).
BACKGROUND = (250, 250, 248)
GRID = (232, 232, 230)
AXES = (205, 205, 202)
OBSTACLE_FILL = (165, 165, 168)
OBSTACLE_EDGE = (90, 90, 95)
OBJECT_FILL = (244, 196, 88)
OBJECT_EDGE = (110, 75, 20)
GHOST_FILL = (70, 150, 90, 55)
GHOST_EDGE = (40, 120, 60)
TRAIL = (30, 60, 150)
BASE = (45, 45, 52)
JOINT_FILL = (255, 255, 255)
LOCKED = (215, 30, 30)
FORCE = (170, 0, 110)
CONTACT = (150, 0, 0)
BROKEN = (150, 150, 150)
HUD_TEXT = (20, 20, 25)

#: Arm colours, cycled over the arms (no pure red / green: those mean "locked" and "grip").
ARM_PALETTE: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180),  # blue
    (255, 127, 14),  # orange
    (148, 103, 189),  # purple
    (23, 160, 175),  # teal
    (140, 86, 75),  # brown
    (227, 119, 194),  # pink
    (110, 110, 110),  # grey
    (160, 160, 30),  # olive
)

_CONTACTS = ("rigid", "point", "relative", "friction")
_PIX_LIMIT = 1.0e5  # pixel coordinates are clipped to +-this (huge values would overflow SDL)


@dataclass
class ArmDrawing:
    """What to draw for one arm.

    Attributes:
        joints: ``(m+1, 2)`` world positions (m): the base, each joint, and the end point.
        contact: contact model, one of ``"rigid" | "point" | "relative" | "friction"``; sets
            the shape of the grasp marker (an unknown string draws a circle).
        locked: ``(m,)`` bool, True for a locked joint (drawn as a red square); ``locked[k]``
            is the joint at ``joints[k]`` (joint 0 sits on the base).
        lam: ``(3,)`` force (fx, fy) in N and moment in N m on the end point from the object.
        grasp_ok: False when the grasp is broken: open grey marker, no arrow.
        grip_load: load / strength in ``[0, inf)``; grasp marker green -> yellow -> red (>= 1).
        name: label drawn next to the base (empty: no label).
        coupled: False for a free arm (released, or approaching its grasp; design doc §12):
            drawn paler, with an open ring at the end point instead of the grasp marker.
    """

    joints: np.ndarray
    contact: str
    locked: np.ndarray
    lam: np.ndarray
    grasp_ok: bool = True
    grip_load: float = 0.0
    name: str = ""
    coupled: bool = True


@dataclass
class SceneDrawing:
    """Everything drawn in one frame (world coordinates in metres, angles in radians).

    Attributes:
        arms: the arms, drawn in palette order.
        object_pose: ``(3,)`` x, y, phi of the box centre.
        object_size: width, height (m) of the box (along its body x and y axes).
        target_pose: ``(3,)`` pose of the translucent ghost box (same size as the object).
        trail: ``(k, 2)`` recent task-point positions, oldest first (fading polyline).
        obstacles: polygons, each ``(p, 2)`` vertices, filled grey.
        contacts: ``(c, 2)`` contact points (physics world), drawn as small dots.
        text: HUD lines, top-left.
    """

    arms: list[ArmDrawing]
    object_pose: np.ndarray
    object_size: tuple[float, float]
    target_pose: np.ndarray
    trail: np.ndarray
    obstacles: list[np.ndarray] = field(default_factory=list)
    contacts: np.ndarray | None = None
    text: list[str] = field(default_factory=list)


def _import_pygame() -> Any:
    """Import pygame(-ce) lazily, with an install hint if it is missing."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame  # noqa: PLC0415
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(_INSTALL_HINT) from exc
    return pygame


def auto_view(points: np.ndarray, margin: float = 0.15) -> tuple[float, float, float, float]:
    """A square view ``(xmin, xmax, ymin, ymax)`` enclosing all ``points``.

    The view is centred on the points' bounding box; its side is the box's larger extent
    ``L`` plus ``margin * L`` on each side (``L`` is taken as 1 m if all points coincide).
    Use it with the bases and the reach circles of the arms (e.g. ``base +- reach`` along x
    and y) to get a view that does not move while the arms do.

    Args:
        points: ``(n, 2)`` world points (non-finite rows are ignored).
        margin: fraction of the larger extent added on every side, ``>= 0``.

    Raises:
        ValueError: no finite points, a wrong shape, or a negative margin.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 1 and pts.size == 2:
        pts = pts.reshape(1, 2)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (n, 2), got {pts.shape}")
    if margin < 0 or not math.isfinite(margin):
        raise ValueError(f"margin must be finite and >= 0, got {margin}")
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) == 0:
        raise ValueError("auto_view needs at least one finite point")
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    extent = float(np.max(hi - lo))
    if extent <= 1e-12:
        extent = 1.0
    half = 0.5 * extent + margin * extent
    return (float(centre[0] - half), float(centre[0] + half), float(centre[1] - half), float(centre[1] + half))


def _scene_points(scene: SceneDrawing) -> np.ndarray:
    """Points the default view contains: all joints, object and target corners, obstacles.

    (Not the full reach circles: with the usual long arms they make the scene tiny. Pass
    ``view=auto_view(...)`` with the bases +- reach for a view that provably never clips.)
    """
    pts: list[np.ndarray] = []
    for arm in scene.arms:
        j = np.asarray(arm.joints, dtype=float).reshape(-1, 2)
        if len(j) and np.all(np.isfinite(j)):
            pts.append(j)
    w, h = (float(v) for v in scene.object_size)
    for pose in (scene.object_pose, scene.target_pose):
        pts.append(box_corners(np.asarray(pose, dtype=float), (w, h)))
    for poly in scene.obstacles:
        pts.append(np.asarray(poly, dtype=float).reshape(-1, 2))
    allp = np.concatenate(pts, axis=0) if pts else np.zeros((0, 2))
    return allp[np.all(np.isfinite(allp), axis=1)]


def _nice_step(span: float, lines: int = 10) -> float:
    """A 1/2/5 x 10^k grid step giving about ``lines`` lines across ``span``."""
    raw = span / max(lines, 1)
    k = math.floor(math.log10(raw))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10**k >= raw:
            return m * 10**k
    return 10.0 ** (k + 1)  # pragma: no cover


def _grip_colour(load: float) -> tuple[int, int, int]:
    """Green (0) -> yellow (0.5) -> red (>= 1)."""
    t = min(max(float(load), 0.0), 1.0) if math.isfinite(load) else 1.0
    if t < 0.5:
        u = t / 0.5
        return (int(40 + u * (235 - 40)), int(170 + u * (200 - 170)), 40)
    u = (t - 0.5) / 0.5
    return (235 - int(u * 15), int(200 * (1.0 - u) + 30 * u), 40 - int(u * 10))


class Renderer:
    """Draw :class:`SceneDrawing` frames with pygame-ce.

    Args:
        render_mode: ``"human"`` (window) or ``"rgb_array"`` (off-screen, returns arrays).
        width, height: frame size in pixels.
        view: ``(xmin, xmax, ymin, ymax)`` in metres; the world-to-pixel map keeps square
            pixels, so the view is centred and padded along the longer axis if its aspect
            differs from the frame's. ``None``: :func:`auto_view` (margin 0.15) of the first
            scene's joints, object and target corners and obstacles, then kept fixed.
        fps: frame rate of the human-mode clock.
        force_scale: metres of arrow per newton of end-point force.

    Attributes:
        moment_scale: radians of moment arc per N m (class default 0.5; the arc is capped
            just below a full turn). Set it on an instance to change it.
        quit_requested: True after the user closed the human window.
    """

    metadata_render_modes = ("human", "rgb_array")
    moment_scale: float = 0.5

    def __init__(
        self,
        render_mode: str,
        *,
        width: int = 640,
        height: int = 640,
        view: tuple[float, float, float, float] | None = None,
        fps: int = 20,
        force_scale: float = 0.004,
    ) -> None:
        if render_mode not in self.metadata_render_modes:
            raise ValueError(f"render_mode must be one of {self.metadata_render_modes}, got {render_mode!r}")
        if int(width) <= 0 or int(height) <= 0:
            raise ValueError(f"width and height must be positive, got {width}x{height}")
        if not fps or fps <= 0:
            raise ValueError(f"fps must be positive, got {fps}")
        if not (force_scale >= 0 and math.isfinite(force_scale)):
            raise ValueError(f"force_scale must be finite and >= 0, got {force_scale}")
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self.fps = int(fps)
        self.force_scale = float(force_scale)
        self.view: tuple[float, float, float, float] | None = None
        if view is not None:
            self._set_view(view)
        self.quit_requested = False
        self._pg: Any = None
        if render_mode == "rgb_array":
            os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        self._pg = _import_pygame()  # fail early, with the install hint
        self._ready = False
        self._window: Any = None
        self._clock: Any = None
        self._canvas: Any = None
        self._background: Any = None
        self._font: Any = None
        self._small_font: Any = None
        self._text_cache: dict[tuple[str, int, tuple[int, int, int]], Any] = {}

    # ------------------------------------------------------------------ set-up
    def _set_view(self, view: tuple[float, float, float, float]) -> None:
        xmin, xmax, ymin, ymax = (float(v) for v in view)
        if not all(math.isfinite(v) for v in (xmin, xmax, ymin, ymax)) or xmax <= xmin or ymax <= ymin:
            raise ValueError(f"view must be finite (xmin, xmax, ymin, ymax) with xmin < xmax, ymin < ymax, got {view}")
        self.view = (xmin, xmax, ymin, ymax)
        sx = self.width / (xmax - xmin)
        sy = self.height / (ymax - ymin)
        self._scale = min(sx, sy)  # pixels per metre, the same along x and y
        self._cx, self._cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
        self._background = None  # the grid depends on the view

    def _init(self) -> None:
        """(Re-)initialise pygame: fonts, the canvas, and the window in human mode."""
        pg = self._pg
        if self.render_mode == "rgb_array":
            os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        pg.font.init()
        if self.render_mode == "human":
            pg.display.init()
            self._window = pg.display.set_mode((self.width, self.height))
            pg.display.set_caption("vd-env")
            self._clock = pg.time.Clock()
            self.quit_requested = False
        self._canvas = pg.Surface((self.width, self.height))
        hud_size = max(14, min(28, self.height // 32))
        self._font = pg.font.Font(None, hud_size)
        self._small_font = pg.font.Font(None, max(12, hud_size - 4))
        self._text_cache = {}
        self._background = None
        self._ready = True

    def close(self) -> None:
        """Release the window and fonts. Idempotent; a later :meth:`render` re-initialises."""
        if not self._ready:
            return
        self._ready = False
        self._font = self._small_font = None
        self._text_cache = {}
        self._canvas = self._background = None
        pg = self._pg
        if self.render_mode == "human" and self._window is not None:
            self._window = None
            self._clock = None
            pg.display.quit()
        # pygame.font is global and cheap to keep; other renderers may still use it.

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ mapping
    def to_pixels(self, pts: np.ndarray) -> np.ndarray:
        """World ``(..., 2)`` points (m) -> pixel ``(..., 2)`` floats (x right, y down)."""
        if self.view is None:
            raise RuntimeError("the view is not set yet: pass view= or render a scene first")
        p = np.asarray(pts, dtype=float)
        px = 0.5 * self.width + (p[..., 0] - self._cx) * self._scale
        py = 0.5 * self.height - (p[..., 1] - self._cy) * self._scale
        out = np.stack([px, py], axis=-1)
        return np.clip(np.nan_to_num(out, nan=-_PIX_LIMIT), -_PIX_LIMIT, _PIX_LIMIT)

    def _px(self, p: np.ndarray) -> tuple[float, float]:
        q = self.to_pixels(p)
        return (float(q[0]), float(q[1]))

    # ------------------------------------------------------------------ drawing
    def render(self, scene: SceneDrawing) -> np.ndarray | None:
        """Draw ``scene``.

        Returns:
            rgb_array mode: a new ``uint8`` array ``(height, width, 3)``; human mode: ``None``
            (the window is updated, its events pumped and the clock ticked at ``fps``).
        """
        if not self._ready:
            self._init()
        if self.view is None:
            pts = _scene_points(scene)
            self._set_view(auto_view(pts) if len(pts) else (-1.0, 1.0, -1.0, 1.0))
        pg = self._pg
        canvas = self._canvas
        if self._background is None:
            self._background = self._make_background()
        canvas.blit(self._background, (0, 0))

        w, h = (float(v) for v in scene.object_size)
        for poly in scene.obstacles:
            self._draw_obstacle(poly)
        self._draw_ghost(np.asarray(scene.target_pose, dtype=float), w, h)
        self._draw_trail(scene.trail)
        self._draw_object(np.asarray(scene.object_pose, dtype=float), w, h)
        for i, arm in enumerate(scene.arms):
            self._draw_arm(arm, ARM_PALETTE[i % len(ARM_PALETTE)])
        for arm in scene.arms:
            self._draw_grasp(arm)
        if scene.contacts is not None:
            self._draw_contacts(scene.contacts)
        if scene.text:
            self._draw_hud(scene.text)

        if self.render_mode == "human":
            self._window.blit(canvas, (0, 0))
            for event in pg.event.get():
                if event.type == pg.QUIT:
                    self.quit_requested = True
            pg.display.flip()
            self._clock.tick(self.fps)
            if self.quit_requested:
                self.close()
                self.quit_requested = True
            return None
        buf = pg.image.tobytes(canvas, "RGB")
        return np.frombuffer(buf, dtype=np.uint8).reshape(self.height, self.width, 3).copy()

    def _make_background(self) -> Any:
        """Background colour, metric grid and axes for the current view (cached)."""
        pg = self._pg
        bg = pg.Surface((self.width, self.height))
        bg.fill(BACKGROUND)
        # World extent actually visible (the padded view).
        half_w = 0.5 * self.width / self._scale
        half_h = 0.5 * self.height / self._scale
        x0, x1 = self._cx - half_w, self._cx + half_w
        y0, y1 = self._cy - half_h, self._cy + half_h
        step = _nice_step(max(x1 - x0, y1 - y0))
        for gx in np.arange(math.ceil(x0 / step) * step, x1 + 1e-9, step):
            px = self._px(np.array([gx, 0.0]))[0]
            colour = AXES if abs(gx) < 0.5 * step else GRID
            pg.draw.line(bg, colour, (px, 0), (px, self.height - 1))
        for gy in np.arange(math.ceil(y0 / step) * step, y1 + 1e-9, step):
            py = self._px(np.array([0.0, gy]))[1]
            colour = AXES if abs(gy) < 0.5 * step else GRID
            pg.draw.line(bg, colour, (0, py), (self.width - 1, py))
        # Scale bar, bottom-right.
        bar = step * self._scale
        y = self.height - 12
        x_end = self.width - 12
        pg.draw.line(bg, (120, 120, 120), (x_end - bar, y), (x_end, y), 2)
        pg.draw.line(bg, (120, 120, 120), (x_end - bar, y - 4), (x_end - bar, y + 4), 2)
        pg.draw.line(bg, (120, 120, 120), (x_end, y - 4), (x_end, y + 4), 2)
        label = self._small_font.render(f"{step:g} m", True, (110, 110, 110))
        bg.blit(label, (x_end - 0.5 * bar - 0.5 * label.get_width(), y - 6 - label.get_height()))
        return bg

    def _px_width(self, metres: float, lo: int, hi: int) -> int:
        return int(min(max(round(metres * self._scale), lo), hi))

    def _draw_obstacle(self, poly: np.ndarray) -> None:
        p = np.asarray(poly, dtype=float).reshape(-1, 2)
        if len(p) < 3 or not np.all(np.isfinite(p)):
            return
        pix = [tuple(q) for q in self.to_pixels(p)]
        self._pg.draw.polygon(self._canvas, OBSTACLE_FILL, pix)
        self._pg.draw.aalines(self._canvas, OBSTACLE_EDGE, True, pix)

    def _draw_ghost(self, pose: np.ndarray, w: float, h: float) -> None:
        if pose.shape[0] < 3 or not np.all(np.isfinite(pose[:3])):
            return
        pg = self._pg
        pix = self.to_pixels(box_corners(pose, (w, h)))
        lo = np.floor(pix.min(axis=0)).astype(int) - 1
        hi = np.ceil(pix.max(axis=0)).astype(int) + 2
        size = np.clip(hi - lo, 1, 4 * max(self.width, self.height))
        overlay = pg.Surface((int(size[0]), int(size[1])), pg.SRCALPHA)
        pg.draw.polygon(overlay, GHOST_FILL, [tuple(q) for q in pix - lo])
        self._canvas.blit(overlay, (int(lo[0]), int(lo[1])))
        pts = [tuple(q) for q in pix]
        pg.draw.lines(self._canvas, GHOST_EDGE, True, pts, 2)
        self._draw_heading(pose, w, GHOST_EDGE)

    def _draw_heading(self, pose: np.ndarray, w: float, colour: tuple[int, int, int]) -> None:
        """Line from the box centre to the middle of its +x face (shows phi)."""
        x, y, phi = (float(v) for v in pose[:3])
        tip = np.array([x + 0.5 * w * math.cos(phi), y + 0.5 * w * math.sin(phi)])
        self._pg.draw.line(self._canvas, colour, self._px(np.array([x, y])), self._px(tip), 2)

    def _draw_trail(self, trail: np.ndarray) -> None:
        t = np.asarray(trail, dtype=float).reshape(-1, 2) if np.size(trail) else np.zeros((0, 2))
        t = t[np.all(np.isfinite(t), axis=1)]
        if len(t) < 2:
            return
        pix = self.to_pixels(t)
        n = len(pix) - 1
        bg, fg = np.array(BACKGROUND, dtype=float), np.array(TRAIL, dtype=float)
        for i in range(n):
            a = 0.15 + 0.85 * (i + 1) / n
            colour = tuple(int(v) for v in bg + a * (fg - bg))
            self._pg.draw.aaline(self._canvas, colour, tuple(pix[i]), tuple(pix[i + 1]), 2)

    def _draw_object(self, pose: np.ndarray, w: float, h: float) -> None:
        if pose.shape[0] < 3 or not np.all(np.isfinite(pose[:3])):
            return
        pg = self._pg
        pts = [tuple(q) for q in self.to_pixels(box_corners(pose, (w, h)))]
        pg.draw.polygon(self._canvas, OBJECT_FILL, pts)
        pg.draw.aalines(self._canvas, OBJECT_EDGE, True, pts)
        pg.draw.lines(self._canvas, OBJECT_EDGE, True, pts, 2)
        self._draw_heading(pose, w, OBJECT_EDGE)
        pg.draw.circle(self._canvas, OBJECT_EDGE, self._px(pose[:2]), 3)

    def _draw_arm(self, arm: ArmDrawing, colour: tuple[int, int, int]) -> None:
        pg = self._pg
        j = np.asarray(arm.joints, dtype=float).reshape(-1, 2)
        if len(j) == 0 or not np.all(np.isfinite(j)):
            return
        pix = self.to_pixels(j)
        if not arm.coupled:  # a free arm: paler
            red, green, blue = (int(0.45 * c + 0.55 * bg) for c, bg in zip(colour, BACKGROUND, strict=True))
            colour = (red, green, blue)
        link_w = self._px_width(0.035, 4, 16)
        r_joint = max(3, int(round(0.62 * link_w)))
        # Base: a dark pedestal (triangle on a floor plate) under the first joint.
        bx, by = float(pix[0, 0]), float(pix[0, 1])
        tri_h = 2.2 * r_joint + 2
        pg.draw.polygon(self._canvas, BASE, [(bx - 1.5 * r_joint - 2, by + tri_h), (bx + 1.5 * r_joint + 2, by + tri_h),
                                            (bx, by)])
        plate_w = int(4.4 * r_joint + 6)
        pg.draw.rect(self._canvas, BASE, pg.Rect(int(bx - 0.5 * plate_w), int(by + tri_h), plate_w,
                                                 max(3, int(0.7 * r_joint))))
        # Links: thick anti-aliased lines, darker outline for contrast.
        red, green, blue = (int(0.6 * c) for c in colour)
        dark = (red, green, blue)
        for a, b in zip(pix[:-1], pix[1:], strict=True):
            pg.draw.line(self._canvas, dark, tuple(a), tuple(b), link_w + 2)
        for a, b in zip(pix[:-1], pix[1:], strict=True):
            pg.draw.aaline(self._canvas, colour, tuple(a), tuple(b), link_w)
        # Joints (base and each joint; the end point gets the grasp marker).
        locked = np.asarray(arm.locked, dtype=bool).reshape(-1)
        for k in range(len(pix) - 1):
            c = (float(pix[k, 0]), float(pix[k, 1]))
            if k < len(locked) and locked[k]:
                s = r_joint + 2
                pg.draw.rect(self._canvas, LOCKED, pg.Rect(int(c[0] - s), int(c[1] - s), 2 * s + 1, 2 * s + 1))
                pg.draw.rect(self._canvas, (90, 0, 0), pg.Rect(int(c[0] - s), int(c[1] - s), 2 * s + 1, 2 * s + 1), 1)
            else:
                pg.draw.aacircle(self._canvas, dark, c, r_joint + 1)
                pg.draw.aacircle(self._canvas, JOINT_FILL, c, max(1, r_joint - 2))
        if arm.name:
            label = self._text(arm.name, small=True, colour=dark)
            self._canvas.blit(label, (int(bx - 0.5 * label.get_width()), int(by + tri_h + 0.7 * r_joint + 4)))

    def _draw_grasp(self, arm: ArmDrawing) -> None:
        """Grasp marker at the end point, then the force arrow and moment arc."""
        pg = self._pg
        j = np.asarray(arm.joints, dtype=float).reshape(-1, 2)
        if len(j) == 0 or not np.all(np.isfinite(j)):
            return
        end = j[-1]
        c = self._px(end)
        r = max(4, int(round(0.62 * self._px_width(0.035, 4, 16))) + 2)
        if not arm.grasp_ok:
            pg.draw.aacircle(self._canvas, BROKEN, c, r + 1, 2)
            return
        if not arm.coupled:  # free: holds nothing, no marker and no force
            pg.draw.aacircle(self._canvas, (60, 60, 60), c, r - 1, 2)
            return
        colour = _grip_colour(float(arm.grip_load))
        edge = (30, 30, 30)
        if arm.contact == "rigid":
            poly = [(c[0] - r, c[1] - r), (c[0] + r, c[1] - r), (c[0] + r, c[1] + r), (c[0] - r, c[1] + r)]
        elif arm.contact == "relative":
            q = 1.3 * r
            poly = [(c[0], c[1] - q), (c[0] + q, c[1]), (c[0], c[1] + q), (c[0] - q, c[1])]
        elif arm.contact == "friction":
            q = 1.35 * r
            poly = [(c[0], c[1] - q), (c[0] + 0.87 * q, c[1] + 0.5 * q), (c[0] - 0.87 * q, c[1] + 0.5 * q)]
        else:  # "point" and unknown
            poly = None
        if poly is None:
            pg.draw.aacircle(self._canvas, colour, c, r)
            pg.draw.aacircle(self._canvas, edge, c, r, 1)
        else:
            pg.draw.polygon(self._canvas, colour, poly)
            pg.draw.aalines(self._canvas, edge, True, poly)

        lam = np.asarray(arm.lam, dtype=float).reshape(-1)
        if len(lam) >= 2 and np.all(np.isfinite(lam[:2])):
            self._draw_force(end, lam[:2])
        if len(lam) >= 3 and math.isfinite(lam[2]):
            self._draw_moment(c, float(lam[2]), r + 5)

    def _draw_force(self, start: np.ndarray, f: np.ndarray) -> None:
        pg = self._pg
        length_px = float(np.hypot(f[0], f[1])) * self.force_scale * self._scale
        if length_px < 2.0:
            return
        max_px = 0.4 * min(self.width, self.height)
        clipped = length_px > max_px
        length_px = min(length_px, max_px)
        d = np.array([f[0], -f[1]]) / float(np.hypot(f[0], f[1]))  # pixel y is down
        s = np.array(self._px(start))
        tip = s + d * length_px
        head = min(12.0, max(6.0, 0.35 * length_px))
        normal = np.array([-d[1], d[0]])
        base = tip - d * head
        shaft_end = tip - d * (0.8 * head)
        pg.draw.aaline(self._canvas, FORCE, tuple(s), tuple(shaft_end), 3)
        tri = [tuple(tip), tuple(base + 0.45 * head * normal), tuple(base - 0.45 * head * normal)]
        pg.draw.polygon(self._canvas, FORCE, tri)
        pg.draw.aalines(self._canvas, FORCE, True, tri)
        if clipped:  # a second head marks a clipped arrow
            tip2 = tip - d * head
            base2 = tip2 - d * head
            pg.draw.polygon(self._canvas, FORCE, [tuple(tip2), tuple(base2 + 0.45 * head * normal),
                                                  tuple(base2 - 0.45 * head * normal)])

    def _draw_moment(self, c: tuple[float, float], m: float, radius: int) -> None:
        pg = self._pg
        sweep = min(abs(m) * self.moment_scale, 1.75 * math.pi)
        if sweep < 0.15:
            return
        # pygame arcs: angles counter-clockwise on screen (y up visually), start at +x.
        start = 0.25 * math.pi
        a0, a1 = (start, start + sweep) if m > 0 else (start - sweep, start)
        rect = pg.Rect(int(c[0] - radius), int(c[1] - radius), 2 * radius, 2 * radius)
        pg.draw.arc(self._canvas, FORCE, rect, a0, a1, 2)
        # Tip at the leading end of the sweep (screen coordinates: y down).
        end_angle = a1 if m > 0 else a0
        e = np.array([c[0] + radius * math.cos(end_angle), c[1] - radius * math.sin(end_angle)])
        tangent = np.array([-math.sin(end_angle), -math.cos(end_angle)]) * (1.0 if m > 0 else -1.0)
        normal = np.array([-tangent[1], tangent[0]])
        tri = [tuple(e + 6 * tangent), tuple(e + 3.5 * normal), tuple(e - 3.5 * normal)]
        pg.draw.polygon(self._canvas, FORCE, tri)

    def _draw_contacts(self, contacts: np.ndarray) -> None:
        p = np.asarray(contacts, dtype=float).reshape(-1, 2) if np.size(contacts) else np.zeros((0, 2))
        p = p[np.all(np.isfinite(p), axis=1)]
        for q in self.to_pixels(p):
            self._pg.draw.circle(self._canvas, CONTACT, (float(q[0]), float(q[1])), 3)

    def _text(self, line: str, *, small: bool = False, colour: tuple[int, int, int] = HUD_TEXT) -> Any:
        key = (line, int(small), colour)
        surf = self._text_cache.get(key)
        if surf is None:
            if len(self._text_cache) > 256:
                self._text_cache.clear()
            font = self._small_font if small else self._font
            surf = font.render(line, True, colour)
            self._text_cache[key] = surf
        return surf

    def _draw_hud(self, lines: list[str]) -> None:
        pg = self._pg
        surfs = [self._text(str(line)) for line in lines]
        pad = 6
        w = max(s.get_width() for s in surfs) + 2 * pad
        h = sum(s.get_height() for s in surfs) + 2 * pad
        panel = pg.Surface((w, h), pg.SRCALPHA)
        panel.fill((255, 255, 255, 190))
        self._canvas.blit(panel, (4, 4))
        y = 4 + pad
        for s in surfs:
            self._canvas.blit(s, (4 + pad, y))
            y += s.get_height()


def write_video(frames: list[np.ndarray], path: str | Path, fps: int) -> Path:
    """Write ``frames`` (each ``uint8 (H, W, 3)``) to ``path`` and return it as a :class:`Path`.

    ``.gif`` uses Pillow (identical consecutive frames are merged by Pillow into one frame
    with the summed duration); ``.mp4`` uses imageio with its ffmpeg plugin
    (``pip install imageio imageio-ffmpeg``). The parent directory is created if needed.

    Raises:
        ValueError: no frames, fps <= 0, mismatched frame shapes, or a suffix other than
            ``.gif`` / ``.mp4``.
        ImportError: the writer's package is missing.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"unsupported video suffix {path.suffix!r}: use '.gif' (Pillow) or '.mp4' (imageio)")
    if not frames:
        raise ValueError("write_video needs at least one frame")
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    arrs: list[NDArray[np.uint8]] = [np.ascontiguousarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    shape = arrs[0].shape
    if len(shape) != 3 or shape[2] != 3 or any(a.shape != shape for a in arrs):
        raise ValueError(f"frames must all be uint8 (H, W, 3) of one shape, got {sorted({a.shape for a in arrs})}")
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        try:
            from PIL import Image  # noqa: PLC0415
        except ImportError as exc:  # pragma: no cover
            raise ImportError("writing .gif needs Pillow: pip install pillow") from exc
        images = [Image.fromarray(a) for a in arrs]
        images[0].save(
            path,
            save_all=True,
            append_images=images[1:],
            duration=max(10, int(round(1000.0 / fps))),
            loop=0,
            optimize=False,
        )
    else:
        try:
            import imageio.v2 as imageio  # noqa: PLC0415
        except ImportError as exc:
            raise ImportError(
                "writing .mp4 needs imageio and its ffmpeg plugin: pip install imageio imageio-ffmpeg"
            ) from exc
        video: list[ArrayLike] = list(arrs)  # mimwrite's stub takes a list of array-likes
        imageio.mimwrite(path, video, fps=fps)
    return path
