# Uneven steps on rough ground with a hand-made CoM surface (paper Eq. 7): the CoM crosses
# surface kinks in the middle of single support, so ω changes within a step and ż jumps there.
name: rough-points
steps:
  - {x: 0.0,  y: -0.06, z: 0.00, apex_velocity: 0.55}
  - {x: 0.50,           z: 0.12, apex_velocity: 0.60}
  - {x: 1.15,           z: 0.30, apex_velocity: 0.55}
  - {x: 1.70,           z: 0.18, apex_velocity: 0.65}
  - {x: 2.35,           z: -0.05, apex_velocity: 0.50}
  - {x: 2.90,           z: 0.05, apex_velocity: 0.35}
com_surface:
  points:
    - [-0.30, 1.02]
    - [0.00, 1.05]
    - [0.30, 1.10]
    - [0.50, 1.16]
    - [0.85, 1.28]
    - [1.15, 1.36]
    - [1.45, 1.30]
    - [1.70, 1.24]
    - [2.05, 1.10]
    - [2.35, 1.00]
    - [2.60, 1.04]
    - [2.90, 1.10]
    - [3.20, 1.12]
lateral:
  com_y: 0.0
  com_vy: 0.02
  min_step_width: 0.02
  max_step_width: 0.5
