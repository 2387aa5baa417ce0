# retro sim: the default catch configuration. These are exactly the built-in defaults (a test checks
# that loading this file changes nothing), so `retro sim` without --config behaves as with this file.
# Copy it, change what you need, and pass it with `retro sim --config my.yaml`. Every field is optional;
# an unknown field is an error (the message names the file, line and field). SI units throughout.

# Planning method: oracle | multi_run_ddp | warm_start_mpc | retro_paper | retro_sensitivity
#   oracle            plans once toward the TRUE intercept (from the simulator's exact ball path)
#   multi_run_ddp     the paper's baseline: a cold DDP re-solve whenever KL > controller.kl_threshold
#   warm_start_mpc    receding horizon: controller.warm_iterations warm DDP iterations at every camera frame
#   retro_paper       RETRO, the paper's desirability form (z = exp(-dV/eta)), triggered by KL > lambda
#   retro_sensitivity RETRO, first-order sensitivity form of the DDP optimum, triggered by KL > lambda
method: retro_sensitivity
duration_s: 2.5        # s of simulated time per throw
seed: 1                # run seed of the default throw (sensor noise, dropped frames, outliers)

controller:
  command_interface: torque     # torque (computed torque + gravity + friction; the Panda's FCI) | position (the drive's position loop)
  control_period_s: 0.001       # s, the 1 kHz tick
  q_home: [0, -0.785398, 0, -2.356194, 0, 1.570796, 0.785398]   # rad, start and retreat pose (Panda "ready")
  min_fused_observations: 3     # camera frames fused after the track started before the first plan
  kl_threshold: 0.594           # lambda (nats): adjust / re-plan when max_t KL(posterior_t || prior_t) exceeds it (retro tune)
  plan_iterations_per_tick: 2   # DDP iterations per 1 kHz tick (time slicing: no tick overruns)
  plan_max_ticks: 60            # ticks of planning before the plan starts (the plan starts this far ahead)
  warm_iterations: 2            # warm_start_mpc: DDP iterations per camera frame (one per tick)
  retro_relinearise: true       # retro_sensitivity: a warm re-plan (warm_iterations) after an adjustment whose step was shortened
  min_horizon_s: 0.08           # s: no adjustment or re-plan closer than this to the intercept
  catch_window_s: 0.15          # s: `catching` state from t_intercept - window to t_intercept + window
  retreat_duration_s: 1.0       # s: minimum-jerk return to q_home after the catch window (at least: stretched to 90 % of the limits)
  give_up_after_s: 3.0          # s after the track started without a plan: back to idle
  joint_stale_s: 0.005          # s: joint state not refreshed for this long -> safe stop
  ball_stale_s: 0.2             # s: no camera frame for this long while planning/executing -> safe stop
  joint_jump_rad: 0.01          # rad: a joint moving more than this + max_joint_speed_rad_s * dt between
  max_joint_speed_rad_s: 3.0    #   two samples is an encoder jump -> safe stop (joint_state_jump)
  reference_bandwidth_rad_s: 20 # rad/s: the commanded state converges to a joint reference (hold, retreat) critically damped at this bandwidth
  torque_rate_jerk_share: 0.5   # torque interface: rate of M(q) x commanded acceleration <= share x dtau_max, what the torque rate limit can follow (0: off)
  tracking:                     # inner law of the torque interface: qdd = qdd_ref + kp e + kd e'
    kp: [400, 400, 400, 400, 400, 400, 400]   # 1/s^2
    kd: [40, 40, 40, 40, 40, 40, 40]          # 1/s
    friction_compensation: true
  reflexes:                     # checks on the measured joint state and torque, each a safe stop (docs/faults.md); 0: off; limits trip 5 % beyond the published ones
    position_margin_rad: 0.01   # rad: a joint beyond q_min - margin or q_max + margin -> joint_position_limit
    velocity_limit_fraction: 1.05   # |qd_i| > this x qd_max_i -> joint_velocity_limit
    torque_limit_fraction: 1.05     # |tau_i| > this x tau_max_i (measured) -> joint_torque_limit
    tracking_error_rad: 0.05    # rad: |q_i - q_cmd_i| beyond this -> tracking_error
    tcp_speed_mps: 1.785        # m/s: 1.05 x the Panda's Cartesian limit 1.7 m/s (Franka's datasheet) -> tcp_speed_limit
    elbow_speed_mps: 1.785      # m/s: the same bound on the elbow (frame 4 origin) -> elbow_speed_limit
    collision_torque_nm: [10, 10, 10, 10, 5, 5, 5]   # N m: the momentum observer's external torque -> collision
    observer_gain_per_s: 100    # 1/s: the observer's bandwidth

intercept:                      # where and when the hand meets the ball (control/intercept.hpp)
  shoulder_m: [0, 0, 0.333]     # m, centre of the reachable shell
  r_min_m: 0.3                  # m, inner radius of the reachable shell
  r_max_m: 0.78                 # m, outer radius (the Panda reaches 0.855 m)
  z_min_m: 0.2                  # m, lowest intercept height
  x_min_m: 0.2                  # m, intercepts in front of the base only
  rest_point_m: [0.45, 0, 0.55] # m, the intercept nearest to this point is preferred
  speed_weight_s: 0.02          # s: score = |p - rest| + weight * |v_ball|
  min_lead_s: 0.25              # s: intercepts at least this far ahead
  max_lead_s: 1.5               # s: and at most this far
  scan_step_s: 0.005            # s, scan step along the predicted path

planner:                        # the DDP catch problem (control/catch_problem.hpp)
  weights:
    position: 20000             # w_p (1/m^2): terminal |tcp - intercept|^2 / 2
    velocity: 3.4               # w_v (s^2/m^2): terminal |J qd - v_hand|^2 / 2 (retro tune)
    acceleration: 0.002         # r: running dt |qdd|^2 / 2
    joint_box: 1000             # penalty outside [q_min + margin, q_max - margin]
    joint_margin_rad: 0.1       # rad
    velocity_box: 100           # penalty outside +- velocity_fraction qd_max
    velocity_fraction: 0.9
    acceleration_fraction: 0.9  # control box: |qdd| <= fraction * qdd_max
  hand_velocity_fraction: 0.4   # wanted hand velocity = fraction * ball velocity at the intercept
  hand_speed_max_m_s: 1.6       # m/s, cap on the wanted hand speed (0.1 under the Panda's 1.7 m/s)
  ddp:
    max_iterations: 60          # accepted steps per solve
    stop_expected_reduction: 1.0e-6   # converged when the expected cost reduction is below this
    line_search_steps: 10       # step sizes 1, 1/2, ..., 2^-(n-1)
    regularisation_initial: 1.0e-9
    regularisation_max: 1.0e9
  retro_paper:                  # the paper form (adjust/paper_form.hpp)
    eta: 1                      # temperature: z = exp(-dV / eta)
    p_min: 1.0e-6               # floor of the passive-dynamics entries p(o_t)
    step_scale: 1               # multiplies delta u (1 = the paper)
    metric: q_uu                # q_uu (one-step Newton) | cost_hessian (the paper's R = l_uu)
  retro_sensitivity:            # step control of the sensitivity form (control/ddp_catch_planner.hpp)
    line_search_steps: 6        # trial lengths 1, 1/2, ..., 2^-(n-1) on the true cost; 0: the plain step
    stale_below_step: 0.25      # a shorter step marks the linearisation stale (controller.retro_relinearise)
  horizon_steps: 50             # T, the plan's DDP knots (dt = time to intercept / T): 25, 50 or 100, the
                                # values the tools are built for (50: the firmware's); `retro sweep --horizon`

tracker:                        # the EKF ball tracker (belief/ball_tracker.hpp)
  measurement_sigma_m: 0.003    # m, camera noise assumed by the filter (1 sigma per axis)
  process_noise_m2_s3: 0.01     # white-acceleration spectral density
  gate_chi2: 16.27              # innovation gate (chi-square, 3 dof, 99.9 %)
  init_observations: 4          # frames of the initial least-squares fit (3..8)
  max_coast_s: 0.3              # s without a fused frame: the track is lost

camera:                         # the simulated camera (sim_hal, docs/plant.md)
  rate_hz: 100                  # frames per second
  latency_s: 0.015              # s, exposure to delivery
  noise_std_m: 0.002            # m, per-axis Gaussian noise
  dropout_probability: 0.02     # a frame is lost
  outlier_probability: 0.005    # a frame is off by N(0, 0.3 m) per axis

events:                         # plant catch geometry (docs/plant.md)
  catch_radius_m: 0.04          # m: ball centre within this distance of the TCP
  catch_max_relative_speed_mps: 5.0   # m/s: faster than this the ball bounces off (a still hand sees ~5.9 m/s)

throw:                          # the default throw (used without --scenario / --random)
  release_time_s: 0.1           # s
  position_m: [3.0, 0.1, 1.3]   # m, release point
  velocity_mps: [-2.7777777777777777, -0.11111111111111112, 3.5811666666666673]  # m/s: aimed at (0.5, 0, 0.55) m in 0.9 s without drag
