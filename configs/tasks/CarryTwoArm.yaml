# Two arms of different lengths (4 and 5 links) carry the box.
name: CarryTwoArm
description: a 4-link and a 5-link arm carry the box rigidly
scenario: ../two_arm.yaml
timing: {control_period: 0.05, planner_dt: 0.05, max_cycles: 300}
randomise:
  target: {x: [-0.1, 0.2], y: [-0.05, 0.25], phi: [-0.4, 0.6]}
  initial_pose: {x: [-0.05, 0.05], y: [-0.05, 0.05], phi: [-0.15, 0.15]}
success: {position_tolerance: 0.01, orientation_tolerance: 0.03, hold_time: 0.5}
