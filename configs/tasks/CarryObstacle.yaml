# A static post beside the straight path, close enough for the box to hit it; the planner
# knows nothing of it.
name: CarryObstacle
description: a post the straight path hits; the planner is blind to it
scenario: ../paper_fig5.yaml
world: pymunk
timing: {control_period: 0.05, planner_dt: 0.05, max_cycles: 300}
randomise:
  target: {x: [0.05, 0.3], y: [0.05, 0.35], phi: [-0.3, 0.7]}
  initial_pose: {x: [-0.05, 0.05], y: [-0.05, 0.05], phi: [-0.15, 0.15]}
  collision_free: true
success: {position_tolerance: 0.01, orientation_tolerance: 0.03, hold_time: 0.5}
physics:
  params: {link_density: 2.0, object_mass: 1.0, grip_strength: 300.0}   # strong grips: the box gets stuck rather than torn away
  obstacle: {size: 0.06, offset: 0.13, along: [0.5, 0.8]}
