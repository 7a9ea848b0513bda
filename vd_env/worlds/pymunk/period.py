"""A copy's physics substeps in one compiled call (numba calling Chipmunk through :mod:`.native`).

Per substep, exactly what the Python loop of :class:`~vd_env.worlds.pymunk.PymunkWorld` does,
in the same order (so the trajectories are the same bit for bit): read every link body's
angle and angular velocity, compute the tracker's torques (:func:`.control.substep_torques`),
set them on the links (and the push's moment on the object), step the space, then read each
holding grasp's constraint impulses as a load.  A grasp whose load passes 1 breaks: the
call returns after that substep so that Python removes its constraints and logs the event,
then calls again for the rest of the period.

Grasp tables (``G`` = the copy's grasps, arms in order): ``cons`` (G, 2) uint64 the
constraint pointers whose impulses make the load (0: none), ``inv`` (G, 2) the matching
``1 / (dt * strength)``; ``holding`` (G,) bool, cleared here when one breaks; ``load`` and
``peak`` (G,) the last and the largest load; ``broke`` (G,) set for the grasps that broke
at the returned substep.

The world calls :func:`run_period` (a period's substeps, then its measurement: the link
bodies' joint angles and velocities and the object's pose, read through pymunk's batch reader
because Chipmunk's own position getter returns a ``cpVect`` by value) and :func:`measure`
(after a reset or a joint lock), each through its entry point (:class:`vd_env.entry.Bound`).
"""

from __future__ import annotations

from numba import njit

from . import native
from .control import UNCOUNTED, substep_torques_into

_A, _W, _T, _STEP, _IMP, _BODY = (native.GET_ANGLE, native.GET_ANGULAR_VELOCITY, native.SET_TORQUE,
                                  native.SPACE_STEP, native.GET_IMPULSE, native.GET_BODY)


@njit(cache=True, **UNCOUNTED)
def _run(fns, space, links, obj, j0, j1, dt, push, push_torque, ref_q, ref_qd, ref_qdd, ref_lam, active,
         base_angle, offsets, n_joints, link_len, mass, moment, gravity, omega, zeta, damping, limit,
         cons, inv, holding, load, peak, broke, out_joint, state, body_torque, rows, scratch):
    """Substeps ``j0 .. j1 - 1`` of one copy's period; returns the substep after which a
    grasp broke (``broke`` says which), or ``j1``.  No reference counting: 25 substeps a period.

    Args:
        fns: :func:`.native.functions`; space, links (L,), obj: the C pointers of the
            copy's space, its link bodies (arms in order) and its object.
        dt: the substep; push, push_torque: whether a push acts and its moment (its force
            is set by the caller before each substep: a ``cpVect`` argument is not portable).
        ref_q, ref_qd, ref_qdd (S, n, M), ref_lam (S, n, 3), active (n, M) and the
            controller's constants: as :func:`.control.substep_torques`.
        cons, inv, holding, load, peak, broke: the grasp tables (module docstring).
        out_joint: (n, M) the actuator torques of the last substep; state (2 L), body_torque
            (L,), rows (L,) = 0 .. L-1, scratch (6, M): scratch.
    """
    L = links.shape[0]
    fa, fw, ft, fstep, fimp = fns[_A], fns[_W], fns[_T], fns[_STEP], fns[_IMP]
    for j in range(j0, j1):
        for k in range(L):
            state[2 * k] = native.call_get(fa, links[k])
            state[2 * k + 1] = native.call_get(fw, links[k])
        substep_torques_into(state, 2, 0, 1, rows, ref_q[j], ref_qd[j], ref_qdd[j], ref_lam[j], active, base_angle,
                             offsets, n_joints, link_len, mass, moment, gravity, omega, zeta, damping, limit,
                             body_torque, out_joint, scratch)
        for k in range(L):
            native.call_set(ft, links[k], body_torque[k])
        if push:
            native.call_set(ft, obj, push_torque)
        native.call_set(fstep, space, dt)
        any_broke = False
        for g in range(holding.shape[0]):
            if not holding[g]:
                continue
            ld = native.call_get(fimp, cons[g, 0]) * inv[g, 0]
            if cons[g, 1] != 0:
                lt = native.call_get(fimp, cons[g, 1]) * inv[g, 1]
                if lt > ld:
                    ld = lt
            load[g] = ld
            if ld > peak[g]:
                peak[g] = ld
            if ld > 1.0:
                holding[g] = False
                broke[g] = True
                any_broke = True
        if any_broke:
            return j
    return j1


@njit(cache=True, **UNCOUNTED)
def measure_links(fns, links, base_angle, offsets, n_joints, active, h, q, qd):
    """One copy's joint angles and velocities (n, M) from its link bodies, the angles
    advanced by ``h`` times the velocities (the world's half-step alignment); padding
    entries keep their values (plus ``h`` times theirs), as the Python loop leaves them."""
    fa, fw = fns[_A], fns[_W]
    n, M = q.shape
    for i in range(n):
        o = offsets[i]
        prev_a = base_angle[i]
        prev_w = 0.0
        for k in range(n_joints[i]):
            a = native.call_get(fa, links[o + k])
            w = native.call_get(fw, links[o + k])
            q[i, k] = a - prev_a
            qd[i, k] = (w - prev_w) if active[i, k] > 0 else 0.0
            prev_a = a
            prev_w = w
    for i in range(n):
        for k in range(M):
            q[i, k] += h * qd[i, k]



@njit(cache=True, **UNCOUNTED)
def read_body(fn, body, reader_data, count, values, order, out):
    """A body's x, y, angle, vx, vy and angular velocity into ``out`` (6,), through the
    batch reader ``fn`` and its buffers (:class:`.native.BodyReader`)."""
    count[0] = 0
    native.call_pair(fn, body, reader_data)
    for k in range(6):
        out[k] = values[order[k]]


@njit(cache=True, **UNCOUNTED)
def measure_copy(fns, links, obj, reader_data, count, values, order, base_angle, offsets, n_joints, active, h,
                 q, qd, task_pose, task_vel, raw):
    """One copy's measured state: :func:`measure_links`, and the object's pose and velocity
    (``raw``, (6,), as read: x, y, angle, vx, vy, w), its pose advanced by ``h`` times its
    velocity (the world's half-step alignment)."""
    measure_links(fns, links, base_angle, offsets, n_joints, active, h, q, qd)
    read_body(fns[_BODY], obj, reader_data, count, values, order, raw)
    task_vel[0] = raw[3]
    task_vel[1] = raw[4]
    task_vel[2] = raw[5]
    task_pose[0] = raw[0] + h * raw[3]
    task_pose[1] = raw[1] + h * raw[4]
    task_pose[2] = raw[2] + h * raw[5]


@njit(cache=True)
def measure(b, links, obj, fns, h, base_angle, offsets, n_joints, reader_data, count, values, order,
            active, q, qd, task_pose, task_vel, raw):
    """:func:`measure_copy` of copy ``b`` of the world's state arrays (B, ...)."""
    measure_copy(fns, links, obj, reader_data, count, values, order, base_angle, offsets, n_joints, active[b], h,
                 q[b], qd[b], task_pose[b], task_vel[b], raw[b])


@njit(cache=True)
def run_period(b, space, links, obj, j0, j1, push, push_torque, ref_q, ref_qd, ref_qdd, ref_lam, active, cons, inv,
               measure_after, fns, dt, h, base_angle, offsets, n_joints, link_len, mass, moment, gravity, omega, zeta,
               damping, limit, reader_data, count, values, order, state_active, q, qd, task_pose, task_vel, raw,
               holding, load, peak, broke, out_joint, scratch_state, body_torque, rows, scratch):
    """:func:`_run` of copy ``b`` with its scratch bound, then, with ``measure_after``
    and no grasp broken before ``j1``, the copy measured (:func:`measure`) into the
    world's state arrays: a control period and its measurement in one call."""
    last = _run(fns, space, links, obj, j0, j1, dt, push, push_torque, ref_q, ref_qd, ref_qdd, ref_lam, active,
                base_angle, offsets, n_joints, link_len, mass, moment, gravity, omega, zeta, damping, limit,
                cons, inv, holding, load, peak, broke, out_joint, scratch_state, body_torque, rows, scratch)
    if measure_after and last == j1:
        measure(b, links, obj, fns, h, base_angle, offsets, n_joints, reader_data, count, values, order,
                state_active, q, qd, task_pose, task_vel, raw)
    return last


# The two kernels above with their fixed arguments in one vd_env.entry.Packed record (the last
# argument), as their entry points call them: converted from Python as one object.
@njit(cache=True)
def run_period_packed(*args):
    return run_period(*args[:-1], *args[-1].args)


@njit(cache=True)
def measure_packed(*args):
    return measure(*args[:-1], *args[-1].args)
