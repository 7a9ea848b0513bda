# Random pushes on the box (Poisson, 0.5 per second, 0.3 s each, 25-50 N and up to 1 N m):
# comparable to the 50 N grip strength.
name: CarryDisturbance
description: random pushes on the box; the team must hold on and recover
scenario: ../paper_fig5.yaml
world: pymunk
timing: {control_period: 0.05, planner_dt: 0.05, max_cycles: 300}
randomise:
  target: {x: [0.05, 0.3], y: [0.05, 0.35], phi: [-0.3, 0.7]}
  initial_pose: {x: [-0.05, 0.05], y: [-0.05, 0.05], phi: [-0.15, 0.15]}
  collision_free: true
success: {position_tolerance: 0.01, orientation_tolerance: 0.03, hold_time: 0.5}
physics:
  params: {link_density: 2.0, object_mass: 1.0}
  disturbance: {force: [25.0, 50.0], torque: [0.0, 1.0], rate: 0.5, duration: 0.3}
