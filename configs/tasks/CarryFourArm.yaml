# Four arms of 3 to 5 links carry the box.
name: CarryFourArm
description: four arms of different lengths (4, 3, 5, 4 links) carry the box rigidly
scenario: ../four_arm.yaml
timing: {control_period: 0.05, planner_dt: 0.05, max_cycles: 300}
randomise:
  target: {x: [-0.05, 0.25], y: [-0.05, 0.25], phi: [-0.3, 0.5]}
  initial_pose: {x: [-0.05, 0.05], y: [-0.05, 0.05], phi: [-0.15, 0.15]}
success: {position_tolerance: 0.01, orientation_tolerance: 0.03, hold_time: 0.5}
