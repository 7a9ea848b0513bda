# Friction grasps: arms 0 and 1 press on the side faces (no joint); arm 2 holds rigidly.
# The grasp holds only while the arms squeeze (the null space of the grasp map).
name: CarryFriction
description: two fingertips hold the box by Coulomb friction only; they must squeeze
scenario: ../paper_fig5.yaml
world: pymunk
timing: {control_period: 0.05, planner_dt: 0.05, max_cycles: 300}
randomise:
  target: {x: [0.05, 0.3], y: [0.05, 0.35], phi: [-0.3, 0.7]}
  initial_pose: {x: [-0.05, 0.05], y: [-0.05, 0.05], phi: [-0.15, 0.15]}
  collision_free: true
success: {position_tolerance: 0.01, orientation_tolerance: 0.03, hold_time: 0.5}
physics:
  params: {link_density: 2.0, object_mass: 1.0, object_friction: 0.8, squeeze: 15.0}
  grasp_types: [friction, friction, rigid]
