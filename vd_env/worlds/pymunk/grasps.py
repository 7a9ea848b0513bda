"""Grasps of the physics world: physical mechanisms joining an arm's end link to the object.

=============  ==========================================================================
``rigid``      a weld: a pivot at the grasp point plus a gear joint (ratio 1) holding the
               relative angle; breaks when the force exceeds ``grip_strength`` or the
               moment exceeds ``grip_torque``.
``point``      a pivot at the grasp point (free to rotate); breaks past ``grip_strength``.
``relative``   a groove joint along the face the relative motion slides on, carrying a
               light slider to which the fingertip is pivoted; breaks past
               ``grip_strength`` (groove or pivot force).  The sliding itself is the
               arm's: its controller tracks the planner's relative motion.
``friction``   no joint: a fingertip circle on the end link pressing on the object's face,
               Coulomb friction only.  It holds only while the arms squeeze; it is lost
               when the fingertip is ``slip_tolerance`` away from its grasp point.
=============  ==========================================================================

A broken grasp's constraints are removed from the space (the arm is then free).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pymunk

GRASP_TYPES: tuple[str, ...] = ("rigid", "point", "relative", "friction")

#: Collision categories (bit masks).
CAT_LINK = 0b001
CAT_OBJECT = 0b010
CAT_FINGERTIP = 0b100
CAT_ALL = 0xFFFFFFFF

#: mass (kg) and moment of the slider of a relative grasp (see :func:`make_grasp`)
SHOE_MASS = 0.01
SHOE_MOMENT = 1e-6


@dataclass
class Grasp:
    """One arm's grasp in one copy's space.

    Attributes:
        arm: arm index.
        kind: one of :data:`GRASP_TYPES`.
        constraints: the pymunk constraints that make it (empty for friction).
        ok: False once broken or slipped off (latched until the copy is reset).
        load: last measured load as a fraction of its strength.
        peak: largest load over the last control period.
        fingertip: the fingertip shape of a friction grasp.
        normal: inward normal of the grasped face in the object frame (friction grasps).
    """

    arm: int
    kind: str
    constraints: list = field(default_factory=list)
    ok: bool = True
    load: float = 0.0
    peak: float = 0.0
    fingertip: pymunk.Shape | None = None
    normal: tuple[float, float] = (0.0, 0.0)

    def force_load(self, dt: float, strength: float, torque_strength: float) -> float:
        """Constraint force (last step's impulse / dt) over the strength (0 when broken)."""
        if not self.ok or not self.constraints:
            return 0.0
        load = self.constraints[0].impulse / (dt * strength)
        if self.kind == "rigid":
            load = max(load, self.constraints[1].impulse / (dt * torque_strength))
        elif self.kind == "relative":
            load = max(load, self.constraints[1].impulse / (dt * strength))
        return load

    def release(self, space: pymunk.Space) -> None:
        """Remove the constraints: the grasp is broken."""
        for c in self.constraints:
            if c in space.constraints:
                space.remove(c)
        self.ok = False


def face_of(point, half_size) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The box face nearest an object-frame point: its two corners and its inward normal."""
    px, py = float(point[0]), float(point[1])
    hw, hh = float(half_size[0]), float(half_size[1])
    # distance to each face line, relative to the half sizes (robust for squares and corners)
    cand = [
        (abs(px + hw), np.array([-hw, -hh]), np.array([-hw, hh]), np.array([1.0, 0.0])),   # left
        (abs(px - hw), np.array([hw, -hh]), np.array([hw, hh]), np.array([-1.0, 0.0])),    # right
        (abs(py + hh), np.array([-hw, -hh]), np.array([hw, -hh]), np.array([0.0, 1.0])),   # bottom
        (abs(py - hh), np.array([-hw, hh]), np.array([hw, hh]), np.array([0.0, -1.0])),    # top
    ]
    cand.sort(key=lambda c: c[0])
    _, a, b, normal = cand[0]
    return a, b, normal


def groove_for(start, end, half_size, margin: float = 1e-3) -> tuple[tuple[float, float], tuple[float, float]]:
    """Groove (object frame) of a relative arm: the face both ends of its motion lie on, or
    the straight segment from start to end when they are not on one face."""
    start = np.asarray(start[:2], dtype=float)
    end = np.asarray(end[:2], dtype=float)
    a, b, _ = face_of(start, half_size)
    a2, b2, _ = face_of(end, half_size)
    on_face = np.allclose(a, a2) and np.allclose(b, b2)
    line = b - a
    dist = lambda p: abs(np.cross(line / np.linalg.norm(line), p - a))  # noqa: E731
    if on_face and dist(start) < margin and dist(end) < margin:
        return (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
    if np.allclose(start, end):
        # a motionless relative contact: a tiny groove (a pivot would also do)
        d = np.array([margin, 0.0])
        return tuple(start - d), tuple(start + d)
    return (float(start[0]), float(start[1])), (float(end[0]), float(end[1]))


def make_grasp(space: pymunk.Space, arm: int, kind: str, obj: pymunk.Body, end_link: pymunk.Body,
               link_length: float, grasp_pose, obj_size, *, relative_motion=None, fingertip_radius: float = 0.01,
               group: int = 0) -> Grasp:
    """Build arm ``arm``'s grasp between ``end_link`` (origin at its centre, along local x)
    and ``obj``, add its constraints to ``space`` and return it."""
    tip = (0.5 * link_length, 0.0)
    half = (0.5 * obj_size[0], 0.5 * obj_size[1])
    gp = (float(grasp_pose[0]), float(grasp_pose[1]))
    if kind == "rigid":
        pivot = pymunk.PivotJoint(obj, end_link, gp, tip)
        gear = pymunk.GearJoint(obj, end_link, end_link.angle - obj.angle, 1.0)
        cons = [pivot, gear]
    elif kind == "point":
        cons = [pymunk.PivotJoint(obj, end_link, gp, tip)]
    elif kind == "relative":
        if relative_motion is None:
            raise ValueError(f"arm {arm}: a relative grasp needs the scenario's relative_motion")
        ga, gb = groove_for(relative_motion.start, relative_motion.end, half)
        # pymunk's groove joint solves its normal impulse with the full 2x2 effective mass
        # and then projects it on the normal, which is only right when that mass is
        # isotropic; at the tip of a rotating link it is not, and the fingertip drifts off
        # the groove by millimetres while sliding.  A light slider ("shoe") whose centre
        # carries both the groove anchor and the fingertip pivot makes the mass nearly
        # isotropic (error ~ 1e-5 m); all its anchors are at its centre, so it never spins.
        shoe = pymunk.Body(SHOE_MASS, SHOE_MOMENT)
        shoe.position = end_link.local_to_world(tip)
        shoe.angle = obj.angle
        space.add(shoe)
        cons = [pymunk.GrooveJoint(obj, shoe, ga, gb, (0.0, 0.0)), pymunk.PivotJoint(shoe, end_link, (0.0, 0.0), tip)]
    elif kind == "friction":
        _, _, normal = face_of(gp, half)
        # the fingertip circle touches the face at the end point: its centre sits one radius
        # outside the face, expressed in the end link's frame
        out_world = -np.array([np.cos(obj.angle) * normal[0] - np.sin(obj.angle) * normal[1],
                               np.sin(obj.angle) * normal[0] + np.cos(obj.angle) * normal[1]])
        c, s = np.cos(end_link.angle), np.sin(end_link.angle)
        off_local = np.array([c * out_world[0] + s * out_world[1], -s * out_world[0] + c * out_world[1]])
        centre = (tip[0] + fingertip_radius * off_local[0], tip[1] + fingertip_radius * off_local[1])
        shape = pymunk.Circle(end_link, fingertip_radius, centre)
        shape.friction = 1.0
        shape.filter = pymunk.ShapeFilter(group=group, categories=CAT_FINGERTIP, mask=CAT_ALL)
        space.add(shape)
        return Grasp(arm=arm, kind=kind, fingertip=shape, normal=(float(normal[0]), float(normal[1])))
    else:
        raise ValueError(f"unknown grasp type {kind!r}; expected one of {', '.join(GRASP_TYPES)}")
    for con in cons:
        con.collide_bodies = False
    space.add(*cons)
    return Grasp(arm=arm, kind=kind, constraints=cons)


def friction_load(grasp: Grasp, obj_shape: pymunk.Shape, mu: float) -> tuple[float, bool]:
    """Friction use ``|f_t| / (mu |f_n|)`` of a friction grasp's last step (1 = at the slip
    limit) and whether the fingertip touches the object at all."""
    tip = grasp.fingertip
    body = None if tip is None else tip.body
    if body is None:
        raise ValueError(f"arm {grasp.arm}: a {grasp.kind} grasp has no fingertip on a body (a friction grasp has)")
    found = []

    def visit(arb):
        a, b = arb.shapes
        if (a is tip and b is obj_shape) or (a is obj_shape and b is tip):
            imp = arb.total_impulse
            nrm = arb.normal
            jn = imp.x * nrm.x + imp.y * nrm.y
            jt = -imp.x * nrm.y + imp.y * nrm.x
            found.append((abs(jt), abs(jn)))

    body.each_arbiter(visit)
    if not found:
        return 0.0, False
    jt = sum(f[0] for f in found)
    jn = sum(f[1] for f in found)
    if jn <= 1e-12:
        return (1.0 if jt > 1e-12 else 0.0), True
    return jt / (mu * jn), True
