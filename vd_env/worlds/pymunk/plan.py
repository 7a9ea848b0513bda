"""A control period's plan and reference in one compiled call (steps 1-2 of the world's
control law, :mod:`vd_env.worlds.pymunk.world`).

From the measured state: copy it into the planner's scratch state, run the planner's RK4 over
the period keeping every planner step as a knot, and interpolate the knots to every physics
substep with the object's dynamics shared over the holding grasps
(:func:`.control.reference_period`).  The same kernels as the step-by-step path in
:meth:`PymunkWorld.step <vd_env.worlds.pymunk.world.PymunkWorld.step>` (the planner's
:func:`~vd_env.planner.kernel.rk4_steps_serial`, one step per call, then the reference), in
the same order, so the reference is the same bit for bit; one call instead of some ten saves
the Python and the dispatch between them.  A copy with an approaching arm (design doc §12)
joins between planner steps, in Python: then nothing is done and the call says so
(:data:`APPROACH`), as it does for a torque that is not finite (:data:`NOT_FINITE`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ...planner.kernel import APPROACHING, rk4_steps_serial
from .control import reference_period

#: What :func:`plan_period` returns: the reference is written; nothing is done because an arm
#: approaches its grasp; nothing is done because the torque is not finite.
PLANNED, APPROACH, NOT_FINITE = 0, 1, 2


@njit(cache=True)
def plan_period(ref_q, ref_qd, ref_qdd, ref_lam, tau_extra, planner_weight,
                t, X, V, q, qd, target, active, mode, start, arrival, tank,
                plan_t, plan_X, plan_V, plan_q, plan_qd, plan_target, plan_active, plan_mode, plan_start, plan_arrival,
                plan_tank, params, ws, n_steps, planner_dt, knot_q, knot_qd, knot_X, knot_V,
                dt, n_sub, share, grasp, squeeze, obj_mass, obj_moment, gravity, feedforward):
    """Plan one control period of every copy from the measured state and write its reference.

    Args:
        ref_q, ref_qd, ref_qdd (B, S, n, M), ref_lam (B, S, n, 3): the reference, written
            (:func:`.control.reference_period`).
        tau_extra (B, n, M), planner_weight: the environment's torque and whether the
            planner's ``tau^i`` is added to it (1.0 or 0.0), as :meth:`Planner.step` takes them.
        t ... arrival: the measured state (:class:`~vd_env.planner.PlannerState`'s fields in order);
            tank: the planner's energy tank (design doc eq. 13.16), not measured: it carries on from
            the period's plan.
        plan_t ... plan_tank: the planner's scratch state, overwritten with the measured
            state and then planned over the period.
        params, ws: the planner's parameters and workspace; n_steps, planner_dt: its steps per
            period and its step.
        knot_q, knot_qd (B, n_steps + 1, n, M), knot_X, knot_V (B, n_steps + 1, 3): the knots, written.
        dt ... feedforward: :func:`.control.reference_period`'s other arguments.

    Returns :data:`PLANNED`, or (nothing written) :data:`NOT_FINITE` if an entry of
    ``tau_extra`` is NaN or infinite, :data:`APPROACH` if an arm of any copy is approaching its grasp.
    """
    for x in tau_extra.flat:
        if not np.isfinite(x):
            return NOT_FINITE
    for b in range(mode.shape[0]):
        for i in range(mode.shape[1]):
            if mode[b, i] == APPROACHING:
                return APPROACH
    plan_t[:] = t
    plan_X[:] = X
    plan_V[:] = V
    plan_q[:] = q
    plan_qd[:] = qd
    plan_target[:] = target
    plan_active[:] = active
    plan_mode[:] = mode
    plan_start[:] = start
    plan_arrival[:] = arrival
    plan_tank[:] = tank
    knot_q[:, 0] = plan_q
    knot_qd[:, 0] = plan_qd
    knot_X[:, 0] = plan_X
    knot_V[:, 0] = plan_V
    for k in range(n_steps):
        rk4_steps_serial(1, planner_dt, plan_t, plan_X, plan_V, plan_q, plan_qd, plan_tank, plan_target, plan_active,
                         plan_mode, tau_extra, planner_weight, plan_start, plan_arrival, params, False, ws)
        knot_q[:, k + 1] = plan_q
        knot_qd[:, k + 1] = plan_qd
        knot_X[:, k + 1] = plan_X
        knot_V[:, k + 1] = plan_V
    tank[:] = plan_tank
    reference_period(knot_q, knot_qd, knot_X, knot_V, planner_dt, dt, n_sub, share, grasp, squeeze,
                     obj_mass, obj_moment, gravity, feedforward, ref_q, ref_qd, ref_qdd, ref_lam)
    return PLANNED


@njit(cache=True)
def plan_period_packed(*args):
    """:func:`plan_period` with its fixed arguments in one :class:`vd_env.entry.Packed` record
    (the last argument), as its entry point calls it."""
    return plan_period(*args[:-1], *args[-1].args)
