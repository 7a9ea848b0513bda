"""The kernel's own kinematics against finite differences (property-based)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from vd_env.kinematics import forward_kinematics, jacobian
from vd_env.planner import kernel

arms = st.integers(min_value=1, max_value=7).flatmap(
    lambda m: st.tuples(
        st.lists(st.floats(0.05, 1.0), min_size=m, max_size=m),  # links
        st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-np.pi, np.pi)),  # base
        st.lists(st.floats(-np.pi, np.pi), min_size=m, max_size=m),  # q
        st.lists(st.floats(-3, 3), min_size=m, max_size=m),  # qdot
        st.lists(st.booleans(), min_size=m, max_size=m),  # active
    )
)


def kernel_kinematics(links, base, q, qd, active):
    m = len(links)
    Jx, Jy = np.zeros(m), np.zeros(m)
    x, y, th, jdx, jdy = kernel.arm_kinematics(
        np.array(base), np.array(links), m, np.array(active, dtype=float), np.array(q), np.array(qd), Jx, Jy
    )
    J = np.stack([Jx, Jy, np.array(active, dtype=float)])
    return np.array([x, y, th]), J, np.array([jdx, jdy, 0.0])


@settings(max_examples=150, deadline=None)
@given(arms)
def test_jacobian_matches_finite_differences(arm):
    links, base, q, qd, _ = arm
    q = np.array(q)
    X, J, _ = kernel_kinematics(links, base, q, qd, [True] * len(q))
    assert np.allclose(X, forward_kinematics(base, links, q), atol=1e-12)
    h = 1e-6
    for j in range(len(q)):
        dq = np.zeros(len(q))
        dq[j] = h
        fd = (forward_kinematics(base, links, q + dq) - forward_kinematics(base, links, q - dq)) / (2 * h)
        assert np.allclose(J[:, j], fd, atol=1e-8), (j, J[:, j], fd)
    assert np.allclose(J, jacobian(base, links, q), atol=1e-12)


@settings(max_examples=150, deadline=None)
@given(arms)
def test_jdot_qdot_is_the_curvature_of_the_end_point_path(arm):
    """Along q(s) = q + s qdot (qddot = 0), d2X/ds2 = Jdot qdot."""
    links, base, q, qd, _ = arm
    q, qd = np.array(q), np.array(qd)
    _, _, jdqd = kernel_kinematics(links, base, q, qd, [True] * len(q))
    h = 1e-4
    fd = (
        forward_kinematics(base, links, q + h * qd)
        - 2 * forward_kinematics(base, links, q)
        + forward_kinematics(base, links, q - h * qd)
    ) / h**2
    scale = 1.0 + np.sum(np.abs(links)) * np.sum(np.abs(qd)) ** 2
    assert np.allclose(jdqd, fd, atol=1e-5 * scale), (jdqd, fd)


@settings(max_examples=100, deadline=None)
@given(arms)
def test_locked_joints_remove_their_jacobian_columns(arm):
    links, base, q, qd, active = arm
    qd = np.array(qd) * np.array(active)  # a locked joint does not move
    X, J, jdqd = kernel_kinematics(links, base, q, qd, active)
    _, J_free, jdqd_free = kernel_kinematics(links, base, q, qd, [True] * len(q))
    for j, is_free in enumerate(active):
        assert np.array_equal(J[:, j], J_free[:, j] if is_free else np.zeros(3))
    # Jdot qdot depends on the motion only, and locked joints contribute none
    assert np.allclose(jdqd, jdqd_free, atol=1e-12)
