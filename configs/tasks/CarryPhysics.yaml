# The paper's three-arm rigid grasp in pymunk contact physics: 0.8 kg links, a 1 kg box,
# welds that break at 50 N, 30 N m motors. The planner plans; the arms must track it.
name: CarryPhysics
description: the paper's setup with physical masses, finite grip and torque limits
scenario: ../paper_fig5.yaml
world: pymunk
timing: {control_period: 0.05, planner_dt: 0.05, max_cycles: 300}
randomise:
  target: {x: [0.05, 0.3], y: [0.05, 0.35], phi: [-0.3, 0.7]}
  initial_pose: {x: [-0.05, 0.05], y: [-0.05, 0.05], phi: [-0.15, 0.15]}
  collision_free: true
success: {position_tolerance: 0.01, orientation_tolerance: 0.03, hold_time: 0.5}
physics:
  params: {link_density: 2.0, object_mass: 1.0, grip_strength: 50.0, torque_limit: 30.0}
