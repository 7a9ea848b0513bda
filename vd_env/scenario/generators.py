"""Scenarios built in code: rings of arms around the object, and random ones for testing.

The paper's cases live in ``configs/``; these generators give scenarios nobody tuned for,
of any team size, which the benchmark (cost against arms) and the invariant tests use.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import grasp_to_world
from ..kinematics import IKError, jacobian, solve_ik
from ..validation import choice
from .reach import target_shortfall
from .spec import CONTACT_TYPES, ArmSpec, ContactType, ProfileType, RelativeMotion, Scenario


def _box_point(size: tuple[float, float], angle: float) -> tuple[float, float]:
    """Where the ray from the box centre at ``angle`` leaves the box."""
    hx, hy = size[0] / 2, size[1] / 2
    c, s = math.cos(angle), math.sin(angle)
    scale = min(hx / abs(c) if abs(c) > 1e-12 else math.inf, hy / abs(s) if abs(s) > 1e-12 else math.inf)
    return c * scale, s * scale


def _best_posture(base, links, pose, *, position_only: bool) -> np.ndarray:
    """An IK solution far from singular postures: several deterministic guesses, keep the
    one whose Jacobian has the largest smallest singular value."""
    best, best_sigma = None, -1.0
    m = len(links)
    for bend in (0.9, -0.9, 0.5, -0.5, 1.3, -1.3):
        for first in np.linspace(-math.pi, math.pi, 8, endpoint=False):
            guess = np.full(m, bend)
            guess[0] = first
            try:
                q = solve_ik(base, links, pose, guess, position_only=position_only)
            except IKError:
                continue
            rows = 2 if position_only else 3
            sigma = float(np.linalg.svd(jacobian(base, links, q)[:rows], compute_uv=False)[-1])
            if sigma > best_sigma:
                best, best_sigma = q, sigma
    if best is None:
        raise IKError("no posture reaches the grasp")
    return best


def ring_scenario(
    n_arms: int,
    *,
    links: tuple[float, ...] | list[tuple[float, ...]] = (0.4, 0.4, 0.4, 0.4),
    contacts: list[ContactType] | None = None,
    fixed_joints: list[tuple[int, ...]] | None = None,
    object_size: tuple[float, float] | None = None,
    target: tuple[float, float, float] = (0.1, 0.08, 0.25),
    relative_shift: float = 0.05,
    relative_profile: ProfileType = "quintic",
    name: str | None = None,
    dt: float = 0.01,
    duration: float = 10.0,
) -> Scenario:
    """``n_arms`` arms evenly spaced around a box, each grasping the face that looks at it.

    Args:
        links: one tuple of link lengths for every arm, or a list with one per arm.
        contacts: contact type per arm (default all rigid).  A ``"relative"`` arm slides by
            ``relative_shift`` along its face with ``relative_profile`` from t = 0.5 s to 2 s.
        fixed_joints: locked joint indices per arm.
        object_size: box size (default grows with the team so grasps do not crowd).
    """
    if n_arms < 1:
        raise ValueError("n_arms must be at least 1")
    per_arm_links = (
        [tuple(links)] * n_arms if not isinstance(links, list) else [tuple(arm_links) for arm_links in links]
    )
    contacts = contacts or ["rigid"] * n_arms
    fixed_joints = fixed_joints or [()] * n_arms
    if object_size is None:
        side = max(0.2, 0.07 * n_arms)
        object_size = (side, side)
    arms = []
    for i in range(n_arms):
        angle = 2 * math.pi * i / n_arms + math.pi + 0.3  # arm_0 on the left, like the paper's
        arm_links = per_arm_links[i]
        reach = sum(arm_links)
        cp = _box_point(object_size, angle)
        # base along the same ray, so that the grasp sits at ~55 % of the arm's reach
        dist = math.hypot(*cp) + 0.55 * reach
        base = (dist * math.cos(angle), dist * math.sin(angle), 0.0)
        grasp = (cp[0], cp[1], angle + math.pi)  # the last link points at the object
        contact = contacts[i]
        q0 = _best_posture(base, arm_links, grasp_to_world(grasp, (0.0, 0.0, 0.0)), position_only=len(arm_links) < 3)
        motion = None
        if contact == "relative":
            tangent = (-math.sin(angle), math.cos(angle))
            end = (grasp[0] + relative_shift * tangent[0], grasp[1] + relative_shift * tangent[1], grasp[2])
            motion = RelativeMotion(start=grasp, end=end, t0=0.5, duration=1.5, profile=relative_profile)
        arms.append(
            ArmSpec(
                name=f"arm_{i}",
                base=base,
                links=arm_links,
                contact=contact,
                grasp=grasp,
                q0=tuple(float(v) for v in q0),
                fixed_joints=tuple(fixed_joints[i]),
                K=(100.0, 100.0, 100.0),
                B=(10.0,) * len(arm_links),
                relative_motion=motion,
            )
        )
    return Scenario(
        name=name or f"ring-{n_arms}",
        arms=tuple(arms),
        task_pose=(0.0, 0.0, 0.0),
        target=(float(target[0]), float(target[1]), float(target[2])),
        object_size=(float(object_size[0]), float(object_size[1])),
        dt=dt,
        duration=duration,
    )


def random_scenario(rng: np.random.Generator, *, allow_point: bool = True, allow_relative: bool = True) -> Scenario:
    """A random feasible scenario: 2-4 arms of 3-5 links, mixed contacts, some locked joints,
    a random target that every holding arm can still reach."""
    for _ in range(50):
        n = int(rng.integers(2, 5))
        links = [tuple(float(v) for v in rng.uniform(0.25, 0.45, int(rng.integers(3, 6)))) for _ in range(n)]
        kinds = ["rigid"] + (["point"] if allow_point else []) + (["relative"] if allow_relative else [])
        contacts: list[ContactType] = ["rigid"]
        contacts += [choice(str(rng.choice(kinds)), "contact", CONTACT_TYPES) for _ in range(n - 1)]
        fixed: list[tuple[int, ...]] = []
        for i in range(n):
            spare = len(links[i]) - (3 if contacts[i] != "point" else 2)
            fixed.append((int(rng.integers(0, len(links[i]))),) if spare > 0 and rng.random() < 0.4 else ())
        target = (float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.4, 0.4)))
        try:
            sc = ring_scenario(n, links=links, contacts=contacts, fixed_joints=fixed, target=target, name="random")
        except IKError:
            continue
        if all(v == 0.0 for v in target_shortfall(sc).values()):
            return sc
    raise RuntimeError("could not draw a feasible random scenario")
