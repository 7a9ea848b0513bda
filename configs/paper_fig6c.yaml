# Tsuji et al., Fig. 6(c): arms 0 and 1 carry rigidly; arm 2 slides along the top face (eq. 38).
# The paper gives no numbers for its Fig. 4; this geometry is the project's reconstruction.
name: paper-fig6c
description: arm_2 performs the relative motion of eq. 38 along the top face
duration: 10.0            # s
dt: 0.01                  # s
task_point:
  pose: [0.0, 0.0, 0.0]
  target: [0.2, 0.25, 0.5235987755982988]   # pi/6
  inertia: [50.0, 50.0, 50.0]               # M_c = diag[50 kg, 50 kg, 50 kg m^2]
object:
  size: [0.2, 0.2]
arms:
  - name: arm_0
    base: [-0.8, -0.4, 0.0]
    links: [0.4, 0.4, 0.4, 0.4]
    contact: rigid
    grasp: [-0.1, 0.0, 0.0]
    q_guess: [1.2, -0.6, -0.6, 0.0]
    K: [100, 100, 100]
    B: [10, 10, 10, 10]
  - name: arm_1
    base: [0.8, -0.4, 0.0]
    links: [0.4, 0.4, 0.4, 0.4]
    contact: rigid
    grasp: [0.1, 0.0, 3.141592653589793]      # pi
    q_guess: [1.9, 0.6, 0.6, 0.0]
    K: [100, 100, 100]
    B: [10, 10, 10, 10]
  - name: arm_2
    base: [0.5, 0.9, 0.0]
    links: [0.4, 0.4, 0.4, 0.4]
    contact: relative
    grasp: [-0.1, 0.1, 4.18879020478639]      # 4 pi / 3
    q_guess: [-1.0, -0.6, -0.6, -0.6]
    K: [100, 100, 100]
    B: [10, 10, 10, 10]
    relative_motion:                          # eq. 38: +0.2 m/s^2 for 1 s, then -0.2 for 1 s
      start: [-0.1, 0.1, 4.18879020478639]
      end: [0.1, 0.1, 4.18879020478639]
      t0: 0.0
      duration: 2.0
      profile: bang-bang
