format: retro-scenario/1
name: "two \"quoted\" throws\n"
seed: 18446744073709551615
integrator: {max_steps_per_call: 5, analytic_jacobian: true}
camera: {rate_hz: 10000, dropout_probability: 1}
throws:
  - {release_time_s: 0, position_m: [1e-300, -0.0, 2], velocity_mps: [0, 0, 0]}
  - {position_m: [.5, 1.5e3, -7], velocity_mps: [1, 2, 3], flight_time_s: 0}
