# Two arms of different lengths (4 and 5 links) hold the box rigidly from the left and right.
name: two-arm
description: a 4-link and a 5-link arm hold the object rigidly from opposite sides
duration: 10.0
dt: 0.01
task_point:
  pose: [0.0, 0.0, 0.0]
  target: [0.1, 0.15, 0.4]
  inertia: [50.0, 50.0, 50.0]
object:
  size: [0.2, 0.2]
arms:
  - name: arm_0
    base: [-0.75, 0.0, 0.0]
    links: [0.45, 0.35, 0.3, 0.2]
    contact: rigid
    grasp: [-0.1, 0.0, 0.0]
    q_guess: [1.317, -1.716, -1.123, 1.522]
  - name: arm_1
    base: [0.75, 0.0, 0.0]
    links: [0.3, 0.3, 0.3, 0.25, 0.2]
    contact: rigid
    grasp: [0.1, 0.0, pi]
    q_guess: [1.633, 0.754, 1.842, 0.186, -1.274]
