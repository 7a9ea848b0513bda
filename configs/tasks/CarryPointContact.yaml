# Fig. 6(b): point contacts only. The expert fixes the position fast but the orientation slowly.
name: CarryPointContact
description: every arm pushes through a point contact (no moments); orientation is barely damped
scenario: ../paper_fig6b.yaml
timing: {control_period: 0.05, planner_dt: 0.05, max_cycles: 300}
randomise:
  target: {x: [0.05, 0.3], y: [0.05, 0.35], phi: [-0.3, 0.7]}
  initial_pose: {x: [-0.05, 0.05], y: [-0.05, 0.05], phi: [-0.15, 0.15]}
success: {position_tolerance: 0.01, orientation_tolerance: 0.03, hold_time: 0.5}
