format: retro-scenario/1
throws:
  - position_m: [3, 0.1, 1.3]
    velocity_mps: [-2.8, -0.1, 4.1]
