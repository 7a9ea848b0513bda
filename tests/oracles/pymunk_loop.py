"""The pymunk world's substeps and measurement as a plain Python loop over pymunk's API.

The package runs a control period's physics substeps in compiled code that calls Chipmunk's C
functions directly (:mod:`vd_env.worlds.pymunk.period`).  This is the same sequence written with
pymunk's Python API: read the link bodies, compute the tracker's torques
(:func:`~vd_env.worlds.pymunk.control.substep_torques`), set them, step the space, read the
grasps' impulses, break a grasp over its strength.  The two must give the same trajectories bit
for bit (``tests/test_physics_compiled.py``); nothing in the package imports this module.
"""

from __future__ import annotations

import numpy as np
import pymunk

from vd_env.worlds.pymunk import control
from vd_env.worlds.pymunk.world import PymunkWorld

try:  # pymunk >= 6.6: whole-space reads and writes in one call (experimental API)
    import pymunk.batch as _batch
except ImportError:  # pragma: no cover
    _batch = None

# property accessors, bypassing pymunk's attribute-typing __setattr__ in the hot loop
_SET_TORQUE = pymunk.Body.torque.fset
_GET_ANGLE = pymunk.Body.angle.fget
_GET_W = pymunk.Body.angular_velocity.fget
_GET_IMPULSE = pymunk.Constraint.impulse.fget


class _BodyIO:
    """Reads link angles/angular velocities and writes body torques of one space per substep.

    With ``pymunk.batch`` one call reads every body's ``[angle, angular velocity]`` record
    and one call writes every body's torque (records in the space's body order; ``rows``
    maps each link to its record).  Without it, a loop over the link bodies does the same.
    """

    def __init__(self, space: pymunk.Space, links: list, *, use_batch: bool = True):
        self.links = links
        if use_batch and _batch is not None:
            F = _batch.BodyFields
            flags = F.ANGLE | F.ANGULAR_VELOCITY
            layout = _batch.get_body_layout(flags)
            self.stride = int(layout.float_stride)
            self.off_a = int(layout[F.ANGLE][0])
            self.off_w = int(layout[F.ANGULAR_VELOCITY][0])
            probe = _batch.Buffer()
            _batch.get_space_bodies(space, F.BODY_ID, probe)
            ids = list(memoryview(probe.int_buf()).cast("P"))
            index = {body_id: r for r, body_id in enumerate(ids)}
            self.rows = np.array([index[body.id] for body in links], dtype=np.int64)
            self.torque = np.zeros(len(ids))
            self._space, self._flags = space, flags
            self._state = _batch.Buffer()
            self._out = _batch.Buffer()
            self._out.set_float_buf(self.torque)   # shares the array's memory
            self._torque_flag = F.TORQUE
            self.read, self.write = self._read_batch, self._write_batch
        else:
            self.stride, self.off_a, self.off_w = 2, 0, 1
            self.rows = np.arange(len(links), dtype=np.int64)
            self.torque = np.zeros(len(links))
            self._state_arr = np.zeros(2 * len(links))
            self.read, self.write = self._read_loop, self._write_loop

    def _read_batch(self) -> np.ndarray:
        buf = self._state
        buf.clear()
        _batch.get_space_bodies(self._space, self._flags, buf)
        return np.frombuffer(buf.float_buf(), dtype=np.float64)

    def _write_batch(self) -> None:
        _batch.set_space_bodies(self._space, self._torque_flag, self._out)

    def _read_loop(self) -> np.ndarray:
        arr = self._state_arr
        arr[0::2] = [_GET_ANGLE(bd) for bd in self.links]
        arr[1::2] = [_GET_W(bd) for bd in self.links]
        return arr

    def _write_loop(self) -> None:
        for bd, tq in zip(self.links, self.torque.tolist(), strict=True):
            _SET_TORQUE(bd, tq)


class PythonLoopWorld(PymunkWorld):
    """:class:`~vd_env.worlds.pymunk.PymunkWorld` with its substeps and measurement in Python."""

    def _build(self, task_pose, q, active, obstacles=()):
        cp = super()._build(task_pose, q, active, obstacles)
        if not hasattr(self, "_io"):
            self._io = {}
        self._io[id(cp)] = _BodyIO(cp.space, cp.links)
        return cp

    def _measure(self, b: int) -> None:
        """Copy b's measured state read body by body in Python (the compiled
        :func:`~vd_env.worlds.pymunk.period.measure_links` is the package's)."""
        cp = self._copies[b]
        s = self.state
        h = 0.5 * self.dt
        for i, chain in enumerate(cp.arm_links):
            prev_a = self._base_angle[i]
            prev_w = 0.0
            for k, body in enumerate(chain):
                a = body.angle
                w = body.angular_velocity
                s.q[b, i, k] = a - prev_a
                s.qd[b, i, k] = (w - prev_w) if s.active[b, i, k] > 0 else 0.0
                prev_a, prev_w = a, w
        o = cp.obj
        pos, vel = o.position, o.velocity
        self._obj_raw[b] = (pos.x, pos.y, o.angle, vel.x, vel.y, o.angular_velocity)  # as read (the lost test's)
        s.task_pose[b] = (pos.x, pos.y, o.angle)
        s.task_vel[b] = (vel.x, vel.y, o.angular_velocity)
        # pymunk moves positions with the previous step's velocity before it updates the
        # velocities, so after a step the body angles and positions lag the velocities by
        # half a step; advancing them by half a step gives a second-order estimate of the
        # state at time t (what the planner's state means, and what the virtual world reports)
        s.q[b] += h * s.qd[b]
        s.task_pose[b] += h * s.task_vel[b]

    def _substeps(self, cp, inputs: tuple, events: list, t0: float, measure: int = -1) -> bool:
        """The period's substeps in a Python loop, in the compiled loop's order; never measures
        (the world then calls :meth:`_measure`, this class's)."""
        p = self.params
        dt, S = self.dt, self.substeps
        space = cp.space
        obj = cp.obj
        io = self._io[id(cp)]
        ref_q, ref_qd, ref_qdd, ref_lam, active, wrench = inputs
        out_joint = self._joint_torque
        torques = control.substep_torques
        omega, zeta, damping = p.tracking_frequency, p.tracking_damping, p.joint_damping
        base_angle, offsets, n_joints = self._base_angle, self._offsets, self._n_joints
        links_len, mass, moment, gravity, limit = self._links, self._mass, self._moment, self._gravity, self._limit
        rows, stride, off_a, off_w, rec = io.rows, io.stride, io.off_a, io.off_w, io.torque
        read, write = io.read, io.write
        impulse = _GET_IMPULSE
        fx, fy, tz = (float(v) for v in wrench)
        push = fx != 0.0 or fy != 0.0 or tz != 0.0
        holding = [g for g in cp.grasps if g.ok and g.constraints]
        inv_f, inv_t = 1.0 / (dt * p.grip_strength), 1.0 / (dt * self._grip_torque)
        for j in range(S):
            braking = bool(cp.brakes)
            if braking:
                self._brake_rates(cp)
            torques(read(), stride, off_a, off_w, rows, ref_q[j], ref_qd[j], ref_qdd[j], ref_lam[j], active,
                    base_angle, offsets, n_joints, links_len, mass, moment, gravity, omega, zeta, damping, limit,
                    rec, out_joint)
            write()
            if push:
                obj.force = (fx, fy)
                obj.torque = tz
            space.step(dt)
            if holding:
                broke = False
                for g in holding:
                    cons = g.constraints
                    load = impulse(cons[0]) * inv_f
                    if g.kind == "rigid":
                        lt = impulse(cons[1]) * inv_t
                        if lt > load:
                            load = lt
                    elif g.kind == "relative":
                        lt = impulse(cons[1]) * inv_f
                        if lt > load:
                            load = lt
                    g.load = load
                    if load > g.peak:
                        g.peak = load
                    if load > 1.0:
                        g.release(space)
                        broke = True
                        events.append({"t": t0 + (j + 1) * dt, "arm": g.arm, "kind": "break", "load": load})
                if broke:
                    holding = [g for g in holding if g.ok]
            if braking:
                self._brakes_stepped(cp)
        return False
