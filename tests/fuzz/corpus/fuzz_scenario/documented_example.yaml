# retro scenario (docs/scenarios.md). Numbers are exact (shortest round-trip form).
format: retro-scenario/1          # required, exactly this string
name: "random throws, seed 99"    # optional, free text
seed: 99                          # optional (default 1): run i of the batch uses seed + i
duration_s: 2.5                   # optional (default 2.5): simulated time limit of each run, s
initial_q: [0, -0.7853981633974483, 0, -2.356194490192345, 0, 1.5707963267948966, 0.7853981633974483]  # rad
ball:                             # optional; every field optional (defaults: a tennis ball)
  mass_kg: 0.057
  radius_m: 0.033
  drag_coefficient: 0.5
  air_density_kgpm3: 1.2
  gravity_mps2: [0, 0, -9.81]
camera:                           # optional; every field optional
  rate_hz: 100                    # frames per second, (0, 10000]
  latency_s: 0.015                # exposure to delivery
  noise_std_m: 0.002              # per-axis Gaussian position noise
  dropout_probability: 0.02       # frame lost (sequence gap), [0, 1]
  outlier_probability: 0.005      # frame off by N(0, outlier_std_m) per axis, [0, 1]
  outlier_std_m: 0.3
  first_exposure_s: 0             # time of frame 0
integrator:                       # optional; every field optional
  relative_tolerance: 1e-05
  absolute_tolerance: 1e-07       # q (rad) and ball position (m)
  absolute_tolerance_velocity: 1e-05  # qd (rad/s) and ball velocity (m/s)
  ball_relative_tolerance: 1e-08  # the ball's states use min(this, relative_tolerance); 0: relative_tolerance
  max_steps_per_call: 20000
  analytic_jacobian: false        # false: SUNDIALS difference quotients
throws:                           # required, at least one
  - release_time_s: 0.1           # optional (default 0.1), simulation time of the release, s
    position_m: [2.9345445144345934, 0.577345784063129, 1.4020588288570555]    # required, base frame
    velocity_mps: [-2.6055612211317807, -0.5035878390841552, 4.11305046397789]  # required
    target_m: [0.3917792407972348, 0.08589478338656387, 0.5411658187691559]     # optional, informative
    flight_time_s: 0.9            # optional, informative (0: unknown)
