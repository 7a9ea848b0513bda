"""What an agent observes and what every step reports: the observation's blocks and scales, the
info keys, the divergence guard's bound.  One place, read by the compiled step that fills them
(:mod:`vd_env.env.compiled`) and by the environments that describe them."""

from __future__ import annotations

#: Contact types in the one-hot of the observation, in this order.
CONTACT_TYPES: tuple[str, ...] = ("rigid", "point", "relative", "friction")
#: Normalisation of the observation (divide by these).
QD_SCALE = 2.0  # rad/s
OFFSET_SCALE = 0.5  # m, end point relative to the task point
ERROR_SCALE = 0.2  # m, task-point position error
VELOCITY_SCALE = 0.2  # m/s, task-point linear velocity
ANGULAR_VELOCITY_SCALE = 0.5  # rad/s
FORCE_SCALE = 50.0  # N, lambda
BASE_SCALE = 1.0  # m, the arm's base relative to the task point
#: A copy whose observed state exceeds this magnitude (m, rad, rad/s, N, N m) has diverged.
STATE_LIMIT = 1e12

#: Every agent's info keys, in the order the envs give them.
AGENT_INFO_KEYS: tuple[str, ...] = (
    "position_error", "orientation_error", "constraint_error", "energy", "success", "failed", "chain_broken",
    "overspeed", "time_to_target", "steps", "joint_failed", "grasp_ok", "grasp_broke", "grasp_slipped", "coupled",
    "object_lost", "min_clearance", "clipped")
#: info keys with one entry per arm: (B, n) in :meth:`MultiArmCore.info_arrays`, the agent's
#: own entry in the parallel env's ``infos[agent]``
PER_ARM_INFO: tuple[str, ...] = ("grasp_ok", "grasp_broke", "grasp_slipped", "coupled")
#: Columns of the compiled step's float and bool info tables, in this order.
INFO_FLOAT: tuple[str, ...] = ("position_error", "orientation_error", "constraint_error", "energy", "time_to_target",
                                "min_clearance")
INFO_BOOL: tuple[str, ...] = ("success", "failed", "chain_broken", "overspeed", "joint_failed", "object_lost")


def observation_layout(max_joints: int, presence: bool = False, other_arms: int = 0) -> list[tuple[str, int, str]]:
    """``(name, size, meaning)`` of each block of an agent's observation, in order; with
    ``other_arms`` (the number of other arms, on tasks whose planner keeps the arms apart: the
    scenario's ``avoidance``, design doc §13) a block of where their joints are; with
    ``presence`` (tasks whose arms leave and join, design doc §12) a last block flags a coupled
    arm, and every block of an absent (free) arm is zero."""
    M = max_joints
    return [
        ("sin_q", M, "sin of joint angles (0 at padding)"),
        ("cos_q", M, "cos of joint angles (0 at padding)"),
        ("qd", M, f"joint velocities / {QD_SCALE} rad/s"),
        ("active", M, "1 for a free joint, 0 for a locked joint or padding"),
        ("tau", M, "planner torque tau^i (eq. 22) / absolute_scale"),
        ("end_offset", 3, f"end point minus task point: x, y / {OFFSET_SCALE} m, angle (wrapped) / pi"),
        ("pose_error", 3, f"target minus task point: x, y / {ERROR_SCALE} m, angle (wrapped) / pi"),
        ("task_velocity", 3,
         f"task point velocity: x, y / {VELOCITY_SCALE} m/s, angle / {ANGULAR_VELOCITY_SCALE} rad/s"),
        ("lambda", 3, f"lambda^i: force x, y and moment / {FORCE_SCALE}"),
        ("base_offset", 2, f"arm base minus task point / {BASE_SCALE} m"),
        ("obstacle", 3, f"obstacle centre minus task point / {OFFSET_SCALE} m, and 1 if there is one (else 0, 0, 0)"),
        ("contact", len(CONTACT_TYPES), "one-hot contact type: " + ", ".join(CONTACT_TYPES)),
    ] + ([("other_arms", 2 * M * other_arms,
           f"every other arm (in arm order) its M joint positions after the base, the last its end point "
           f"(x, y minus the task point / {OFFSET_SCALE} m; 0 at padding)")] if other_arms else []) + (
        [("present", 1, "1 if the arm is coupled (an agent now), else 0 (and the whole observation 0)")]
        if presence else [])


def observation_size(max_joints: int, presence: bool = False, other_arms: int = 0) -> int:
    """Length of one agent's observation (:func:`observation_layout`)."""
    return sum(size for _, size, _ in observation_layout(max_joints, presence, other_arms))
