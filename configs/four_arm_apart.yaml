# Four arms of 3, 4, 4 and 5 links: two hold the sides, two hold the top face from above, as in
# four_arm.yaml, but arms 2 and 3 start 10 cm apart (centre lines; their end links are 10 cm apart
# on the top face): arm 2 reaches over the top, arm 3 comes in from below on the left.  In
# four_arm.yaml their links cross 0.3-2 cm apart, overlapping in the physics world (links are 4 cm
# thick).  CarryFourArm v2 (vd_env.tasks.load.TASK_VERSIONS).
name: four-arm-apart
description: four arms of different lengths (3 to 5 links) hold the object rigidly, arms 2 and 3 apart
duration: 10.0
dt: 0.01
task_point:
  pose: [0.0, 0.0, 0.0]
  target: [0.15, 0.15, 0.3]
  inertia: [50.0, 50.0, 50.0]
object:
  size: [0.2, 0.2]
arms:
  - name: arm_0
    base: [-0.8, -0.3, 0.0]
    links: [0.4, 0.4, 0.4, 0.4]
    contact: rigid
    grasp: [-0.1, 0.0, 0.0]
    q_guess: [2.543, -1.771, -1.309, 0.537]
  - name: arm_1
    base: [0.8, -0.3, 0.0]
    links: [0.5, 0.4, 0.3]
    contact: rigid
    grasp: [0.1, 0.0, pi]
    q_guess: [-2.962, -1.982, 1.803]
  - name: arm_2
    base: [0.55, 0.8, 0.0]
    links: [0.35, 0.35, 0.35, 0.35, 0.35]
    contact: rigid
    grasp: [0.05, 0.1, -pi/2]
    q_guess: [2.407, 0.492, 1.697, 0.527, -0.411]
  - name: arm_3
    base: [-0.55, 0.8, 0.0]
    links: [0.45, 0.4, 0.35, 0.2]
    contact: rigid
    grasp: [-0.05, 0.1, -pi/2]
    q_guess: [-2.076, 1.689, 0.514, -1.699]
