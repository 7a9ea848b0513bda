# The paper's failure tolerance: a joint of one arm locks at a random moment mid-episode.
name: CarryJointFailure
description: a random joint of a random arm locks at a random time between 0.5 s and 4 s
scenario: ../paper_fig5.yaml
timing: {control_period: 0.05, planner_dt: 0.05, max_cycles: 300}
randomise:
  target: {x: [0.05, 0.3], y: [0.05, 0.35], phi: [-0.3, 0.7]}
  initial_pose: {x: [-0.05, 0.05], y: [-0.05, 0.05], phi: [-0.15, 0.15]}
  joint_failure: {time: [0.5, 4.0]}
success: {position_tolerance: 0.01, orientation_tolerance: 0.03, hold_time: 0.5}
