"""Planar geometry shared by every room of the package: angles, rotations, poses, boxes,
and the symmetric 3x3 inverse that the planner, the IK and the tracking controller solve.

Poses are ``[x, y, phi]`` (m, m, rad) with any batch dimensions first.  Nothing here knows
about arms, scenarios or worlds.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


def wrap_angle(angle):
    """Wrap angles to ``(-pi, pi]`` (works on scalars and arrays; an array comes back new)."""
    if isinstance(angle, (float, int)):  # the scalar path stays in Python floats (called per step)
        scalar = (float(angle) + math.pi) % (2.0 * math.pi) - math.pi
        return math.pi if scalar == -math.pi else scalar
    wrapped = np.mod(np.asarray(angle, dtype=float) + np.pi, 2.0 * np.pi)
    wrapped -= np.pi
    if wrapped.ndim == 0:
        return math.pi if wrapped == -np.pi else float(wrapped)
    wrapped[wrapped == -np.pi] = np.pi
    return wrapped


def rotation(phi: float) -> np.ndarray:
    """The 2-D rotation matrix ``R(phi)``."""
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


def grasp_to_world(grasp, task_pose) -> np.ndarray:
    """World pose of a grasp point: ``[p_c + R(phi_c) cp, phi_c + cphi]`` (design doc, section 2)."""
    p = np.asarray(task_pose[:2], dtype=float) + rotation(task_pose[2]) @ np.asarray(grasp[:2], dtype=float)
    return np.array([p[0], p[1], task_pose[2] + grasp[2]])


def pose_errors(target: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and wrapped orientation (rad) errors of ``pose`` against ``target``, batch first."""
    d = np.asarray(target) - np.asarray(pose)
    return np.hypot(d[..., 0], d[..., 1]), np.abs(wrap_angle(d[..., 2]))


def box_corners(pose, size) -> np.ndarray:
    """``(4, 2)`` world corners of a ``size = (width, height)`` box centred on ``pose``,
    counter-clockwise from the lower left in the box frame."""
    w, h = float(size[0]) / 2.0, float(size[1]) / 2.0
    local = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
    return np.asarray(pose[:2], dtype=float) + local @ rotation(float(pose[2])).T


def in_box_frame(points: np.ndarray, pose_path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates ``(x, y)`` of ``points`` (T, ..., 2) in the frame of each pose of ``pose_path`` (T, 3)."""
    extra = (slice(None),) + (None,) * (points.ndim - 2)
    rel = points - pose_path[extra + (slice(0, 2),)]
    c, sn = np.cos(pose_path[:, 2])[extra], np.sin(pose_path[:, 2])[extra]
    return c * rel[..., 0] + sn * rel[..., 1], -sn * rel[..., 0] + c * rel[..., 1]


@nb.njit(cache=True, inline="always")
def sym3_cofactors(a00, a01, a02, a11, a12, a22):
    """Cofactors and determinant of the symmetric 3x3 ``[[a00 a01 a02] [. a11 a12] [. . a22]]``:
    returns ``(c00, c01, c02, c11, c12, c22, det)``; its inverse is ``c / det``.

    Undivided on purpose: each caller (the planner's ``(A A^T)^-1``, the batched IK, the
    tracking controller's ``(G G^T)^-1``) checks ``det`` against its own regularisation
    first.  Written out because numba's ``np.linalg`` on 3x3 blocks costs more than the
    whole solve."""
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    return c00, c01, c02, c11, c12, c22, a00 * c00 + a01 * c01 + a02 * c02


@nb.njit(cache=True, inline="always")
def wrap_angle_compiled(angle):
    """:func:`wrap_angle` of a float in compiled code, bit for bit: ``np.mod(angle + pi, 2 pi) - pi``
    (numpy's ``mod``: C ``fmod`` moved onto the divisor's sign), with -pi reported as pi."""
    b = 2.0 * np.pi
    m = np.fmod(angle + np.pi, b)
    if m != 0.0:
        if (b < 0.0) != (m < 0.0):
            m += b
    else:
        m = math.copysign(0.0, b)
    w = m - np.pi
    return np.pi if w == -np.pi else w
