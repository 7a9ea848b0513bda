"""Obstacles and the other arms as virtual forces (design doc §13).

Two kinds of term join the virtual dynamics, both chosen so that the paper's stability
argument carries over (``H + U`` never rises with rigid grasps, eq. 13.10):

* **potentials** ``U = k/2 (d0 - d)^2`` on a clearance ``d < d0`` (eq. 13.1): the box (at the
  task point, its exact outline) against obstacle discs, each link against the discs, each link
  against every link of the other arms.  The box's force reaches the object through the holding
  arms' ``tau^i``, mapped by ``A^T G^+`` like eq. 22's spring (eq. 13.4); the links' forces are
  joint torques ``-dU/dq^i`` (eqs. 13.6-13.7), each arm taking the gradient in its own joints
  only, so that a pair of arms shares one potential;
* a **gyroscopic force** on the task point, ``F_g = g(d) sigma J2 pdot_c`` (eq. 13.9): it is
  perpendicular to the velocity, does no work, and turns the object around a post that stands
  on its straight path, where the potentials alone hold it in a local minimum.

The compiled parts (``@njit(inline="always")``) are called from
:func:`vd_env.planner.kernel.derivatives`; the numpy parts below them (:func:`avoidance_potential`,
:func:`clearances`) evaluate ``U`` and the clearances of a state for the energy, the tests and
the env's episode report.  The numpy code is written independently of the compiled code (plain
loops over every pair, no bounding tests), and ``tests/test_obstacles.py`` checks the kernel's
torques against the finite-difference gradient of :func:`avoidance_potential`.

numba's on-disk cache keys each compiled function on its own file: a change here alone leaves
the kernels that inline these functions (:mod:`vd_env.planner.kernel`, :mod:`vd_env.env.compiled`)
cached as they were; delete their ``__pycache__/*.nbi`` (or change those files) after editing.

Obstacles are discs ``(x, y, radius)`` in the world frame (a polygon becomes its circumscribed
disc, :func:`polygon_disc`), at most :data:`MAX_OBSTACLES` per copy; a radius <= 0 is no obstacle.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry import sym3_cofactors

#: Obstacle discs kept per copy of a batch.
MAX_OBSTACLES = 4
#: Order of :meth:`vd_env.scenario.Avoidance.as_array` in the kernel's parameter record.
AVOID_FIELDS = ("object_gain", "object_range", "link_gain", "link_range", "arm_gain", "arm_range", "gyro_gain",
                "gyro_range", "link_radius", "detour_margin", "arm_null_space", "energy_tank")
(A_KO, A_DO, A_KL, A_DL, A_KA, A_DA, A_KG, A_DG, A_RL, A_DM, A_AN, A_ET) = range(len(AVOID_FIELDS))
#: Half a link's thickness (m) in the physics world: the clearances' where a scenario has no avoidance.
PHYSICAL_LINK_RADIUS = 0.02
#: = kernel.RELATIVE and kernel.COUPLED (not imported: the kernel imports this module)
RELATIVE_CODE, COUPLED_CODE, POINT_CODE = 2, 0, 1


def polygon_disc(poly) -> tuple[float, float, float]:
    """The disc ``(x, y, r)`` that circumscribes a convex polygon about its vertex mean."""
    poly = np.asarray(poly, dtype=float).reshape(-1, 2)
    centre = poly.mean(axis=0)
    return float(centre[0]), float(centre[1]), float(np.sqrt(((poly - centre) ** 2).sum(axis=1)).max())


# ---------------------------------------------------------------------------- compiled geometry
@njit(cache=True, inline="always")
def _closest_on_segment(px, py, ax, ay, bx, by):
    """The point of segment ``a b`` closest to ``p``."""
    dx = bx - ax
    dy = by - ay
    l2 = dx * dx + dy * dy
    s = 0.0
    if l2 > 0.0:
        s = ((px - ax) * dx + (py - ay) * dy) / l2
        s = min(1.0, max(0.0, s))
    return ax + s * dx, ay + s * dy


@njit(cache=True, inline="always")
def box_disc(X, half_w, half_h, cx, cy):
    """Closest point ``w`` of the box (centre and angle ``X``, half sizes) to a disc centre ``c``:
    returns ``(dist, nx, ny, vx, vy)`` with ``dist = |c - w|`` (negative inside: minus the depth),
    ``n`` the unit vector from ``w`` to ``c`` and ``v = w - p_c`` (world frame)."""
    c = math.cos(X[2])
    s = math.sin(X[2])
    rx = cx - X[0]
    ry = cy - X[1]
    lx = c * rx + s * ry  # R^T (c - p_c)
    ly = -s * rx + c * ry
    qx = min(half_w, max(-half_w, lx))
    qy = min(half_h, max(-half_h, ly))
    ex = lx - qx
    ey = ly - qy
    dist = math.sqrt(ex * ex + ey * ey)
    if dist > 1e-12:
        ex /= dist
        ey /= dist
    else:  # the centre is inside: leave through the nearest face
        pen_x = half_w - abs(lx)
        pen_y = half_h - abs(ly)
        if pen_x < pen_y:
            ex, ey = (1.0 if lx >= 0.0 else -1.0), 0.0
            qx = half_w * ex
            qy = ly
            dist = -pen_x
        else:
            ex, ey = 0.0, (1.0 if ly >= 0.0 else -1.0)
            qx = lx
            qy = half_h * ey
            dist = -pen_y
    return dist, c * ex - s * ey, s * ex + c * ey, c * qx - s * qy, s * qx + c * qy


@njit(cache=True, inline="always")
def joint_points(base, links, m, q, out):
    """Joint positions ``o_0 = base .. o_m = end point`` of one arm into ``out`` (m + 1, 2)."""
    th = base[2]
    x = base[0]
    y = base[1]
    out[0, 0] = x
    out[0, 1] = y
    for k in range(m):
        th += q[k]
        x += links[k] * math.cos(th)
        y += links[k] * math.sin(th)
        out[k + 1, 0] = x
        out[k + 1, 1] = y


@njit(cache=True, inline="always")
def _push_link(pts, k, xx, xy, ux, uy, f, torque):
    """Add ``f dd/dq_j = f u^T J2 (x - o_j)`` for the joints ``j <= k`` that move link ``k``'s point
    ``x`` (eqs. 13.6-13.7; ``u`` the unit direction in which ``d`` grows)."""
    for j in range(k + 1):
        torque[j] += f * (uy * (xx - pts[j, 0]) - ux * (xy - pts[j, 1]))


@njit(cache=True, inline="always")
def link_torques(i, n, n_joints, links, contact, mode, active, avoid, obst, pts, self_motion, torque):
    """Arm ``i``'s avoidance torque ``-dU/dq^i`` into ``torque`` (M,) (zeroed here): its links
    against the obstacle discs ``obst`` (K, 3) and against the links of every other arm but the
    pairs of end links of two holding arms (eq. 13.5).  ``pts`` (n, M + 1, 2) holds every arm's
    joint positions (:func:`joint_points`).  With ``self_motion`` (``arm_null_space``, unless the
    energy tank falls back to the full term, eq. 13.18) the arms' part acts in the arm's
    self-motion only (eq. 13.14; a holding arm: ``active`` (M,) its free joints)."""
    m = n_joints[i]
    for k in range(torque.shape[0]):
        torque[k] = 0.0
    kl = avoid[A_KL]
    dl = avoid[A_DL]
    ka = avoid[A_KA]
    da = avoid[A_DA]
    rl = avoid[A_RL]
    pushed = False  # any pair of links within range: else the arms' part is zero, and so its projection
    for k in range(m):
        ax = pts[i, k, 0]
        ay = pts[i, k, 1]
        bx = pts[i, k + 1, 0]
        by = pts[i, k + 1, 1]
        if ka <= 0.0:
            break
        half = 0.5 * links[i, k]
        mx = 0.5 * (ax + bx)
        my = 0.5 * (ay + by)
        own_end = k == m - 1 and contact[i] != RELATIVE_CODE and mode[i] == COUPLED_CODE
        for j in range(n):
            if j == i:
                continue
            for kk in range(n_joints[j]):
                if own_end and kk == n_joints[j] - 1 and contact[j] != RELATIVE_CODE and mode[j] == COUPLED_CODE:
                    continue  # two links held by the object: their gap is the grasps', not the plan's
                cx0 = pts[j, kk, 0]
                cy0 = pts[j, kk, 1]
                cx1 = pts[j, kk + 1, 0]
                cy1 = pts[j, kk + 1, 1]
                reach = half + 0.5 * links[j, kk] + da + 2.0 * rl
                ex = 0.5 * (cx0 + cx1) - mx
                ey = 0.5 * (cy0 + cy1) - my
                if ex * ex + ey * ey >= reach * reach:  # too far apart for any pair of points
                    continue
                # closest pair of two segments in the plane: an end point of one against the other
                best = math.inf
                px = py = ox = oy = 0.0
                for e in range(4):
                    if e < 2:  # an end of link k against link kk
                        sx = ax if e == 0 else bx
                        sy = ay if e == 0 else by
                        tx, ty = _closest_on_segment(sx, sy, cx0, cy0, cx1, cy1)
                        own_x, own_y, oth_x, oth_y = sx, sy, tx, ty
                    else:
                        sx = cx0 if e == 2 else cx1
                        sy = cy0 if e == 2 else cy1
                        tx, ty = _closest_on_segment(sx, sy, ax, ay, bx, by)
                        own_x, own_y, oth_x, oth_y = tx, ty, sx, sy
                    dx = own_x - oth_x
                    dy = own_y - oth_y
                    d2 = dx * dx + dy * dy
                    if d2 < best:
                        best = d2
                        px, py, ox, oy = own_x, own_y, oth_x, oth_y
                dc = math.sqrt(best)
                d = dc - 2.0 * rl
                if d >= da or dc <= 1e-12:
                    continue
                _push_link(pts[i], k, px, py, (px - ox) / dc, (py - oy) / dc, ka * (da - d), torque)
                pushed = True
    if pushed and self_motion and contact[i] != RELATIVE_CODE and mode[i] == COUPLED_CODE:
        _self_motion(pts[i], m, active, contact[i] == POINT_CODE, torque)
    if kl > 0.0:
        for k in range(m):
            ax = pts[i, k, 0]
            ay = pts[i, k, 1]
            bx = pts[i, k + 1, 0]
            by = pts[i, k + 1, 1]
            for o in range(obst.shape[0]):
                r = obst[o, 2]
                if r <= 0.0:
                    continue
                xx, xy = _closest_on_segment(obst[o, 0], obst[o, 1], ax, ay, bx, by)
                ux = xx - obst[o, 0]
                uy = xy - obst[o, 1]
                dc = math.sqrt(ux * ux + uy * uy)
                d = dc - r - rl
                if d >= dl or dc <= 1e-12:
                    continue
                _push_link(pts[i], k, xx, xy, ux / dc, uy / dc, kl * (dl - d), torque)


@njit(cache=True, inline="always")
def _self_motion(p, m, active, point, torque):
    """``torque <- N torque`` with ``N = I - A^T (A A^T)^-1 A`` (eq. 13.14): the part of a holding
    arm's torque that moves no end point (``A tau = 0``), so it never reaches ``lambda`` nor the
    object.  ``A``'s rows: ``J`` at the end point ``p[m]`` and, for a rigid grasp, the angle's row
    ``active``; a tiny ``(A A^T)`` regularisation keeps it finite at singular postures."""
    ex = p[m, 0]
    ey = p[m, 1]
    a00 = a01 = a02 = a11 = a12 = a22 = 0.0
    b0 = b1 = b2 = 0.0
    for k in range(m):
        a = active[k]
        jx = -(ey - p[k, 1]) * a
        jy = (ex - p[k, 0]) * a
        jr = 0.0 if point else a
        a00 += jx * jx
        a01 += jx * jy
        a02 += jx * jr
        a11 += jy * jy
        a12 += jy * jr
        a22 += jr * jr
        b0 += jx * torque[k]
        b1 += jy * torque[k]
        b2 += jr * torque[k]
    eps = 1e-9
    if point:
        a22 = 1.0  # one row fewer: the 3x3 solve with the angle's row and column the identity's
        b2 = 0.0
    a00 += eps
    a11 += eps
    a22 += eps
    c00, c01, c02, c11, c12, c22, det = sym3_cofactors(a00, a01, a02, a11, a12, a22)
    y0 = (c00 * b0 + c01 * b1 + c02 * b2) / det
    y1 = (c01 * b0 + c11 * b1 + c12 * b2) / det
    y2 = (c02 * b0 + c12 * b1 + c22 * b2) / det
    for k in range(m):
        a = active[k]
        jr = 0.0 if point else a
        torque[k] -= -(ey - p[k, 1]) * a * y0 + (ex - p[k, 0]) * a * y1 + jr * y2


@njit(cache=True, inline="always")
def object_force(X, V, target, half_w, half_h, avoid, obst):
    """The avoidance wrench ``(F_x, F_y, M)`` on the task point: the box's potential force
    against each disc (eq. 13.3) plus the gyroscopic force (eq. 13.9)."""
    f0 = 0.0
    f1 = 0.0
    f2 = 0.0
    ko = avoid[A_KO]
    do = avoid[A_DO]
    kg = avoid[A_KG]
    dg = avoid[A_DG]
    for o in range(obst.shape[0]):
        r = obst[o, 2]
        if r <= 0.0:
            continue
        dist, nx, ny, vx, vy = box_disc(X, half_w, half_h, obst[o, 0], obst[o, 1])
        d = dist - r
        if ko > 0.0 and d < do:  # F = k (d0 - d) dd/dX,  dd/dp = -n,  dd/dphi = -(v x n)
            f = ko * (do - d)
            f0 -= f * nx
            f1 -= f * ny
            f2 -= f * (vx * ny - vy * nx)
        if kg > 0.0 and d < dg:
            # sigma: turn away from the side of the line to the target that the disc is on
            cross = (target[0] - X[0]) * (obst[o, 1] - X[1]) - (target[1] - X[1]) * (obst[o, 0] - X[0])
            sigma = -1.0 if cross > 0.0 else 1.0
            u = 1.0 - max(d, 0.0) / dg
            g = kg * u * u * sigma
            f0 -= g * V[1]  # g J2 pdot = g (-pdot_y, pdot_x)
            f1 += g * V[0]
    return f0, f1, f2


@njit(cache=True, inline="always")
def detour_reference(X, xr0, xr1, half_w, half_h, avoid, obst):
    """The task point's position reference ``p_r`` with a detour round the obstacle discs
    (eq. 13.11): while the straight segment from ``p_c`` to the reference ``x_r`` passes a disc
    closer than ``R = r_o + |h| + m`` (the box's circumscribed disc plus ``detour_margin`` m, at
    most the target's own distance to the disc), ``p_r = p_c + |x_r - p_c| t`` with ``t`` the
    unit tangent from ``p_c`` to the circle ``R`` round the nearest such disc on the side of the
    straight line away from it (the side with room); else ``x_r`` itself.  ``p_r`` is
    continuous: where the segment grazes the circle the tangent is the straight direction."""
    margin = avoid[A_DM]
    if margin <= 0.0:
        return xr0, xr1
    px = X[0]
    py = X[1]
    ex = xr0 - px
    ey = xr1 - py
    l2 = ex * ex + ey * ey
    if l2 <= 1e-18:
        return xr0, xr1
    box_r = math.sqrt(half_w * half_w + half_h * half_h)
    best_s = math.inf
    cx = cy = rc = 0.0
    for o in range(obst.shape[0]):
        r = obst[o, 2]
        if r <= 0.0:
            continue
        ox = obst[o, 0]
        oy = obst[o, 1]
        big = min(r + box_r + margin, math.hypot(xr0 - ox, xr1 - oy))  # the target stays outside the circle
        s = ((ox - px) * ex + (oy - py) * ey) / l2
        if s <= 0.0 or s >= 1.0:  # the disc is behind the task point or beyond the reference
            continue
        qx = px + s * ex - ox
        qy = py + s * ey - oy
        if qx * qx + qy * qy >= big * big or s >= best_s:
            continue
        best_s = s
        cx = ox
        cy = oy
        rc = big
    if best_s == math.inf:
        return xr0, xr1
    wx = cx - px
    wy = cy - py
    dc = math.sqrt(wx * wx + wy * wy)
    if dc <= 1e-12:
        return xr0, xr1
    # the disc left of the line (cross > 0): pass on its right, turning (c - p) clockwise
    sig = -1.0 if ex * wy - ey * wx > 0.0 else 1.0
    beta = math.asin(rc / dc) if dc > rc else 0.5 * math.pi
    cb = math.cos(sig * beta)
    sb = math.sin(sig * beta)
    ux = wx / dc
    uy = wy / dc
    length = math.sqrt(l2)
    return px + length * (cb * ux - sb * uy), py + length * (sb * ux + cb * uy)


@njit(cache=True, inline="always")
def _segment_distance2(px, py, ax, ay, bx, by):
    """``|p - x|^2`` for ``x`` the point of segment ``a b`` nearest ``p`` (squared: the minimum of
    many is taken before the one square root)."""
    abx = bx - ax
    aby = by - ay
    l2 = abx * abx + aby * aby
    s = 0.0
    if l2 != 0.0:
        s = min(1.0, max(0.0, ((px - ax) * abx + (py - ay) * aby) / l2))
    dx = ax + s * abx - px
    dy = ay + s * aby - py
    return dx * dx + dy * dy


@njit(cache=True, inline="always")
def _segments_distance2(a0x, a0y, a1x, a1y, b0x, b0y, b1x, b1y):
    """The squared distance of segments ``a`` and ``b`` that do not cross: in the plane their closest
    pair has an end point of one of them."""
    return min(min(min(_segment_distance2(a0x, a0y, b0x, b0y, b1x, b1y),
                       _segment_distance2(a1x, a1y, b0x, b0y, b1x, b1y)),
                   _segment_distance2(b0x, b0y, a0x, a0y, a1x, a1y)),
               _segment_distance2(b1x, b1y, a0x, a0y, a1x, a1y))


@njit(cache=True, inline="always")
def smallest_clearance(X, q, n_joints, base, links, contact, half_w, half_h, link_radius, obst, pts):
    """The smallest clearance of one copy (m, surfaces apart): the box and every link against the
    obstacle discs, every pair of links of different arms but two grasping end links (the env's
    ``min_clearance`` info, per step; :func:`copy_clearances` in numpy, the same to rounding);
    ``inf`` where there is nothing to measure.  ``pts`` (n, M + 1, 2) is scratch.  Squared
    distances, one root per disc and one for the arms: it runs in every env step."""
    n = n_joints.shape[0]
    for i in range(n):
        joint_points(base[i], links[i], n_joints[i], q[i], pts[i])
    best = math.inf
    c = s = 0.0
    if obst.shape[0] > 0:  # the box's frame, for the discs only
        c = math.cos(X[2])
        s = math.sin(X[2])
    for o in range(obst.shape[0]):
        r = obst[o, 2]
        if r <= 0.0:
            continue
        rx = obst[o, 0] - X[0]
        ry = obst[o, 1] - X[1]
        lx = c * rx + s * ry
        ly = -s * rx + c * ry
        ox = max(abs(lx) - half_w, 0.0)
        oy = max(abs(ly) - half_h, 0.0)
        d = math.sqrt(ox * ox + oy * oy) if ox > 0.0 or oy > 0.0 else -min(half_w - abs(lx), half_h - abs(ly))
        best = min(best, d - r)
        near2 = math.inf
        for i in range(n):
            for k in range(n_joints[i]):
                near2 = min(near2, _segment_distance2(obst[o, 0], obst[o, 1], pts[i, k, 0], pts[i, k, 1],
                                                      pts[i, k + 1, 0], pts[i, k + 1, 1]))
        best = min(best, math.sqrt(near2) - r - link_radius)
    near2 = math.inf
    near = math.inf
    for i in range(n):
        for j in range(i + 1, n):
            for k in range(n_joints[i]):
                a0x, a0y, a1x, a1y = pts[i, k, 0], pts[i, k, 1], pts[i, k + 1, 0], pts[i, k + 1, 1]
                for kk in range(n_joints[j]):
                    if (contact[i] != RELATIVE_CODE and contact[j] != RELATIVE_CODE and k == n_joints[i] - 1
                            and kk == n_joints[j] - 1):
                        continue  # two grasping end links: their gap is the grasps'
                    b0x, b0y, b1x, b1y = pts[j, kk, 0], pts[j, kk, 1], pts[j, kk + 1, 0], pts[j, kk + 1, 1]
                    # no pair of points is nearer than the midpoints' distance less the half lengths:
                    # a pair that cannot come nearer than ``near`` is skipped
                    gx = 0.5 * (b0x + b1x - a0x - a1x)
                    gy = 0.5 * (b0y + b1y - a0y - a1y)
                    reach = near + 0.5 * (links[i, k] + links[j, kk])
                    if gx * gx + gy * gy >= reach * reach:
                        continue
                    d2 = _segments_distance2(a0x, a0y, a1x, a1y, b0x, b0y, b1x, b1y)
                    if d2 < near2:
                        near2 = d2
                        near = math.sqrt(d2)
    return min(best, near - 2.0 * link_radius)


@njit(cache=True, inline="always")
def potential_copy(X, n_joints, links, contact, mode, half_w, half_h, avoid, obst, pts):
    """``U`` of one copy (eqs. 13.2, 13.5), compiled: the box and every link against the discs
    ``obst``, every pair of links of different arms once but the end links of two holding arms
    (as :func:`link_torques` counts them, whose torques are its gradient).  ``pts`` (n, M + 1, 2)
    must hold every arm's joint positions (:func:`joint_points`).  The energy tank's books
    (:func:`vd_env.planner.kernel.energy_copy`) need it in every RK4 step; :func:`avoidance_potential`
    is the numpy one, the same to rounding."""
    n = n_joints.shape[0]
    ko, do, kl, dl = avoid[A_KO], avoid[A_DO], avoid[A_KL], avoid[A_DL]
    ka, da, rl = avoid[A_KA], avoid[A_DA], avoid[A_RL]
    total = 0.0
    for o in range(obst.shape[0]):
        r = obst[o, 2]
        if r <= 0.0:
            continue
        dist, _nx, _ny, _vx, _vy = box_disc(X, half_w, half_h, obst[o, 0], obst[o, 1])
        d = dist - r
        if d < do:
            total += 0.5 * ko * (do - d) ** 2
        for i in range(n):
            for k in range(n_joints[i]):
                d = math.sqrt(_segment_distance2(obst[o, 0], obst[o, 1], pts[i, k, 0], pts[i, k, 1],
                                                 pts[i, k + 1, 0], pts[i, k + 1, 1])) - r - rl
                if d < dl:
                    total += 0.5 * kl * (dl - d) ** 2
    if ka <= 0.0:
        return total
    for i in range(n):
        held_i = contact[i] != RELATIVE_CODE and mode[i] == COUPLED_CODE
        for j in range(i + 1, n):
            held_j = contact[j] != RELATIVE_CODE and mode[j] == COUPLED_CODE
            for k in range(n_joints[i]):
                a0x, a0y, a1x, a1y = pts[i, k, 0], pts[i, k, 1], pts[i, k + 1, 0], pts[i, k + 1, 1]
                for kk in range(n_joints[j]):
                    if held_i and held_j and k == n_joints[i] - 1 and kk == n_joints[j] - 1:
                        continue  # two links held by the object (as link_torques)
                    b0x, b0y, b1x, b1y = pts[j, kk, 0], pts[j, kk, 1], pts[j, kk + 1, 0], pts[j, kk + 1, 1]
                    # no pair of points is nearer than the midpoints' distance less the half lengths
                    gx = 0.5 * (b0x + b1x - a0x - a1x)
                    gy = 0.5 * (b0y + b1y - a0y - a1y)
                    reach = 0.5 * (links[i, k] + links[j, kk]) + da + 2.0 * rl
                    if gx * gx + gy * gy >= reach * reach:
                        continue
                    d2 = _segments_distance2(a0x, a0y, a1x, a1y, b0x, b0y, b1x, b1y)
                    d = math.sqrt(d2) - 2.0 * rl
                    if d < da:
                        total += 0.5 * ka * (da - d) ** 2
    return total


# ---------------------------------------------------------------------------- numpy: U and clearances
def _joint_points_np(arm, q) -> np.ndarray:
    th = arm.base[2] + np.cumsum(np.asarray(q, dtype=float)[: arm.n_joints])
    steps = np.asarray(arm.links)[:, None] * np.stack([np.cos(th), np.sin(th)], axis=1)
    return np.vstack([np.asarray(arm.base[:2], dtype=float), arm.base[:2] + np.cumsum(steps, axis=0)])


def _point_segment(p, a, b) -> float:
    abx, aby = float(b[0] - a[0]), float(b[1] - a[1])
    l2 = abx * abx + aby * aby
    s = 0.0 if l2 == 0.0 else min(1.0, max(0.0, ((p[0] - a[0]) * abx + (p[1] - a[1]) * aby) / l2))
    return float(np.hypot(a[0] + s * abx - p[0], a[1] + s * aby - p[1]))


def _segment_segment(a0, a1, b0, b1) -> float:
    # in the plane the closest pair of two segments has an end point of one of them, unless they cross
    d = min(_point_segment(a0, b0, b1), _point_segment(a1, b0, b1), _point_segment(b0, a0, a1),
            _point_segment(b1, a0, a1))
    return d


def _box_disc_np(pose, size, centre) -> float:
    """Signed distance from the box (pose, size) to a point (negative inside)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rx, ry = float(centre[0] - pose[0]), float(centre[1] - pose[1])
    lx, ly = c * rx + s * ry, -s * rx + c * ry
    hw, hh = 0.5 * float(size[0]), 0.5 * float(size[1])
    ox, oy = max(abs(lx) - hw, 0.0), max(abs(ly) - hh, 0.0)
    if ox > 0.0 or oy > 0.0:
        return float(np.hypot(ox, oy))
    return -min(hw - abs(lx), hh - abs(ly))


def copy_clearances(scenario, task_pose, q, discs, link_radius: float) -> dict[str, float]:
    """One copy's clearances (m, surfaces apart): ``object`` (box to the nearest disc), ``links``
    (any link to the nearest disc), ``arms`` (any two links of different arms but the pairs of
    end links of two grasping arms, whose gap is the grasps'); ``inf`` where there is nothing to
    measure.  The env's ``min_clearance`` info is the smallest of the three over an episode."""
    out = {"object": math.inf, "links": math.inf, "arms": math.inf}
    pts = [_joint_points_np(arm, q[i]) for i, arm in enumerate(scenario.arms)]
    held = [arm.contact != "relative" for arm in scenario.arms]
    for x, y, r in discs:
        if r <= 0:
            continue
        c = np.array([x, y])
        out["object"] = min(out["object"], _box_disc_np(task_pose, scenario.object_size, c) - r)
        for p in pts:
            for a, b in zip(p[:-1], p[1:], strict=True):
                out["links"] = min(out["links"], _point_segment(c, a, b) - r - link_radius)
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            for k, (a0, a1) in enumerate(zip(pts[i][:-1], pts[i][1:], strict=True)):
                for kk, (b0, b1) in enumerate(zip(pts[j][:-1], pts[j][1:], strict=True)):
                    if held[i] and held[j] and k == len(pts[i]) - 2 and kk == len(pts[j]) - 2:
                        continue
                    out["arms"] = min(out["arms"], _segment_segment(a0, a1, b0, b1) - 2 * link_radius)
    return out


def avoidance_potential(scenario, avoidance, task_pose, q, discs) -> float:
    """``U`` of one copy (eqs. 13.2, 13.5): the potentials of the box and every link against the
    discs and of every pair of links of different arms (each pair once), in N m."""
    a = avoidance
    spring = lambda k, d0, d: 0.5 * k * (d0 - d) ** 2 if d < d0 else 0.0  # noqa: E731
    pts = [_joint_points_np(arm, q[i]) for i, arm in enumerate(scenario.arms)]
    total = 0.0
    for x, y, r in discs:
        if r <= 0:
            continue
        c = np.array([x, y])
        total += spring(a.object_gain, a.object_range, _box_disc_np(task_pose, scenario.object_size, c) - r)
        for p in pts:
            for s0, s1 in zip(p[:-1], p[1:], strict=True):
                total += spring(a.link_gain, a.link_range, _point_segment(c, s0, s1) - r - a.link_radius)
    held = [arm.contact != "relative" for arm in scenario.arms]
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            for k, (a0, a1) in enumerate(zip(pts[i][:-1], pts[i][1:], strict=True)):
                for kk, (b0, b1) in enumerate(zip(pts[j][:-1], pts[j][1:], strict=True)):
                    if held[i] and held[j] and k == len(pts[i]) - 2 and kk == len(pts[j]) - 2:
                        continue  # two end links held by the object (every arm coupled)
                    total += spring(a.arm_gain, a.arm_range, _segment_segment(a0, a1, b0, b1) - 2 * a.link_radius)
    return total
