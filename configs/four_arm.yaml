# Four arms of 3, 4, 4 and 5 links: two hold the sides, two hold the top face from above.
name: four-arm
description: four arms of different lengths (3 to 5 links) hold the object rigidly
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
    q_guess: [2.162, 0.909, 1.397, 0.621, -0.377]
  - name: arm_3
    base: [-0.55, 0.8, 0.0]
    links: [0.45, 0.4, 0.35, 0.2]
    contact: rigid
    grasp: [-0.05, 0.1, -pi/2]
    q_guess: [0.433, -1.511, -0.774, 0.282]
