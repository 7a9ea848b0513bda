# Fig. 6(c): arms 0 and 1 carry while arm 2 slides along the top face (eq. 38).
name: CarrySlide
description: two arms carry while the third slides its end point along the top face
scenario: ../paper_fig6c.yaml
timing: {control_period: 0.05, planner_dt: 0.05, max_cycles: 300}
randomise:
  target: {x: [0.05, 0.3], y: [0.05, 0.35], phi: [-0.3, 0.7]}
  initial_pose: {x: [-0.05, 0.05], y: [-0.05, 0.05], phi: [-0.15, 0.15]}
success: {position_tolerance: 0.01, orientation_tolerance: 0.03, hold_time: 0.5}
