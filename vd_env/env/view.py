"""Drawing one copy of a :class:`~vd_env.env.core.MultiArmCore`: its task-point trail and a
lazily opened :class:`~vd_env.render.Renderer` (shared by the PettingZoo and Gymnasium envs)."""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING

import gymnasium
import numpy as np

if TYPE_CHECKING:
    from ..render import Renderer

#: Frames per second of ``human`` rendering and of videos.
RENDER_FPS = 20
#: Task-point positions kept for the trail.
TRAIL_LENGTH = 200


class CopyView:
    """The trail and renderer of copy ``index`` of ``core``.

    Call :meth:`restart` after a reset and :meth:`record` after every step; :meth:`render`
    draws (``render_mode`` ``"rgb_array"`` returns the frame, ``"human"`` shows it).
    """

    def __init__(self, core, render_mode: str | None, index: int = 0):
        self.core = core
        self.render_mode = render_mode
        self.index = index
        self._renderer: Renderer | None = None  # opened at the first render() (pygame is imported then)
        self._trail: deque = deque(maxlen=TRAIL_LENGTH)

    def restart(self) -> None:
        self._trail.clear()
        self.record()

    def record(self) -> None:
        if self.render_mode is None:  # nothing will draw the trail (and the compiled step builds no snapshot)
            return
        self._trail.append(self.core.snap.task_pose[self.index, :2].copy())

    def render(self):
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self.core.snap is None:
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            from ..render import Renderer

            self._renderer = Renderer(self.render_mode, view=self.core.view(), fps=RENDER_FPS)
        return self._renderer.render(self.core.scene(self.index, np.array(self._trail)))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
