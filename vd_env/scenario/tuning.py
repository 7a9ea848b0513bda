"""``inertia: auto``: choose the task point's virtual inertia ``M_c`` (and, if needed, the
arms' joint damping) so that every task direction is near critically damped.

``M_c`` is a design choice of the method, not the object's mass (eq. 17).  The paper's 50 kg
(and 50 kg m^2) is far too heavy for the small moments point contacts produce: on Fig. 6(b)
the orientation swings for a minute.  Linearising the planner about a posture (design doc
§10) gives the task point the dynamics

    (M_c + M_a) Xddot_c + D Xdot_c = K (X_c* - X_c),
    M_a = sum_i G^i W^i G^iT,   D = sum_i G^i W^i A^i B^i A^iT W^i G^iT,

with ``K = sum_i G^i G^i+ K^i`` (paper law, eq. 22) or ``sum_i G^i K^i_H G^iT`` (contact
springs).  Per direction ``j`` the damping ratio is ``d_j / (2 sqrt(k_j (M_c,j + m_j)))``:
:func:`tune_inertia` sets ``M_c,j = d_j^2 / (4 k_j) - m_j`` (critical damping) wherever that
is above a small floor, and where even the floor leaves a direction below
:data:`MIN_DAMPING_RATIO`, first scales every arm's ``B`` up until it is not.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..geometry import rotation
from ..kinematics import jacobian
from .spec import Scenario

#: The tuning raises the arms' damping until no direction is below this ratio.
MIN_DAMPING_RATIO = 0.7
#: Smallest ``M_c`` per direction, as a fraction of the arms' own task-space inertia ``m_j``.
INERTIA_FLOOR = 0.02


def task_space_linearisation(scenario: Scenario, law: str = "paper", pose=None):
    """``(M_a, D, K)`` (3x3 each) of the task point at the scenario's initial posture
    (``pose`` defaults to ``task_pose``); see the module docstring."""
    pose = np.asarray(scenario.task_pose if pose is None else pose, dtype=float)
    M_a, D, K = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3))
    for arm in scenario.arms:
        if not arm.holds_object:
            continue
        free = np.ones(arm.n_joints)
        free[list(arm.fixed_joints)] = 0.0
        H = np.eye(3) if arm.contact == "rigid" else np.eye(3)[:2]
        A = H @ (jacobian(arm.base, arm.links, np.asarray(arm.q0)) * free)
        W = np.linalg.pinv(A @ A.T)
        r = rotation(pose[2]) @ np.asarray(arm.grasp[:2], dtype=float)
        G = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-r[1], r[0], 1.0]]) @ H.T
        M_a += G @ W @ G.T
        D += G @ W @ A @ np.diag(np.asarray(arm.B) * free) @ A.T @ W @ G.T
        gains = np.diag(arm.K)
        K += G @ np.linalg.pinv(G) @ gains if law == "paper" else G @ (H @ gains @ H.T) @ G.T
    return M_a, D, K


def _smallest_eigenvalue(X: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric part of ``X``, relative to its trace."""
    sym = 0.5 * (X + X.T)
    return float(np.linalg.eigvalsh(sym)[0] / max(np.trace(sym), 1e-300))


def damping_ratios(scenario: Scenario, law: str = "paper") -> np.ndarray:
    """Per task direction (x, y, phi), the linearised damping ratio with the scenario's ``M_c``."""
    M_a, D, K = task_space_linearisation(scenario, law)
    m, d, k = np.diag(M_a), np.diag(D), np.diag(K)
    return d / (2.0 * np.sqrt(k * (np.asarray(scenario.inertia) + m)))


def tune_inertia(scenario: Scenario, law: str = "paper") -> Scenario:
    """The scenario with ``M_c`` (and, if needed, every arm's ``B``) chosen for near-critical
    damping in each task direction; ``inertia_auto`` is set.  See the module docstring."""
    M_a, D, K = task_space_linearisation(scenario, law)
    m, d, k = np.diag(M_a), np.diag(D), np.diag(K)
    weakest = min(_smallest_eigenvalue(X) for X in (M_a, D, K))
    if not weakest > 1e-9:
        raise ValueError("the holding arms cannot drive every task direction (x, y and phi): the linearised "
                         "stiffness, damping or inertia is singular; add an arm or a rigid grasp")
    floor = INERTIA_FLOOR * m
    zeta_at_floor = d / (2.0 * np.sqrt(k * (m + floor)))
    beta = max(1.0, float(np.max(MIN_DAMPING_RATIO / zeta_at_floor)))
    d = beta * d
    inertia = np.maximum(floor, d * d / (4.0 * k) - m)
    arms = tuple(replace(a, B=tuple(beta * b for b in a.B)) for a in scenario.arms) if beta > 1.0 else scenario.arms
    mx, my, mphi = (float(v) for v in inertia)
    return replace(scenario, arms=arms, inertia=(mx, my, mphi), inertia_auto=True)
