# A heavy box: the plan asks for torques the motors cannot give (the limits bind).
name: CarryHeavy
description: a 120 kg box with 30 N m motors; torque limits bind and grasps are loaded
scenario: ../paper_fig5.yaml
world: pymunk
timing: {control_period: 0.05, planner_dt: 0.05, max_cycles: 300}
randomise:
  target: {x: [0.05, 0.3], y: [0.05, 0.35], phi: [-0.3, 0.7]}
  initial_pose: {x: [-0.05, 0.05], y: [-0.05, 0.05], phi: [-0.15, 0.15]}
  collision_free: true
success: {position_tolerance: 0.01, orientation_tolerance: 0.03, hold_time: 0.5}
physics:
  params: {link_density: 2.0, object_mass: 120.0, grip_strength: 200.0, torque_limit: 30.0}
