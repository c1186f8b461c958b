# The thesis's chapter-2 setup (K. Muelling 2013, sections 2.3-2.4.1): the biomimetic player against a
# ball launcher serving randomly over a 2 m x 0.75 m area at the robot's end of the table; the table
# 30 cm from the robot (section 3.3.1); the thesis's ball constants and impact coefficients
# (section 2.4.1); 60 Hz vision with noise, the EKF and the hitting-plane predictor. Every value is
# the project's default; units SI, world frame of tabletennis/frames.py. Component seeds (launcher,
# camera, strategy) are derived from `seed` (tabletennis/scenario.py).
world:
  mode: event
  scene:
    table_length: 2.74
    table_width: 1.525
    table_height: 0.76
    table_thickness: 0.025
    table_gap: 0.3
    table_top_below_base: 0.9
    net_height: 0.1525
    net_overhang: 0.1525
    net_thickness: 0.005
  ball:
    radius: 0.02
    mass: 0.0027
    drag_coefficient: 0.47
    air_density: 1.293
    area: 0.0013
    lift_coefficient: 0.6
    magnus: false
    gravity: 9.81
    inertia_ratio: 0.6666666666666666
  impacts:
    law: thesis
    table:
      normal_restitution: 0.92
      tangential_factor: 0.73
      friction: 0.1875
    racket:
      normal_restitution: 0.78
      tangential_factor: 1.0
      friction: 0.1875
    net:
      normal_restitution: 0.05
      tangential_factor: 0.5
      friction: 0.3
    floor:
      normal_restitution: 0.8
      tangential_factor: 0.8
      friction: 0.3
  event:
    time_step: 0.002
    drag_hold_steps: 5
    racket_impulse_on_arm: false
    max_racket_speed: 20.0
    max_racket_acceleration: 1000.0
    discrete_contact_approximation: lagged
  compliant:
    integration_scheme: runge_kutta3
    accuracy: 0.0001
    max_step: 0.001
    stiction_tolerance: 0.01
    ball:
      point_stiffness: 54000.0
      dissipation: 0.0
      friction: 0.1875
    table:
      point_stiffness: 54000.0
      dissipation: 0.1065
      friction: 0.1875
    racket:
      point_stiffness: 54000.0
      dissipation: 0.24
      friction: 0.1875
    net:
      point_stiffness: 54000.0
      dissipation: 20.0
      friction: 0.3
    floor:
      point_stiffness: 54000.0
      dissipation: 0.3
      friction: 0.3
  park_position:
  - 1.5
  - -3.5
  - 0.0
  max_ball_speed: 50.0
launcher:
  mode: random
  launcher_x: 0.0
  launcher_distance: 0.2
  launcher_height: 0.25
  target_center:
  - 0.0
  - 0.45
  target_size:
  - 2.0
  - 0.75
  bounce_distance:
  - 0.2
  - 0.9
  oscillation_period: 10.0
  oscillation_unit: serves
  spin: none
  spin_rate: 0.0
  start_time: 0.5
  serve_interval:
  - 2.0
  - 4.0
  seed: 2968811710
  max_redraws: 50
  checks:
    net_clearance: 0.02
    table_margin: 0.02
    tolerance: 0.001
    max_speed: 15.0
    horizon: 3.0
    reference_step: 0.01
  replay: null
perception:
  vision:
    period: 0.016666666666666666
    offset: 0.00025
    noise_std:
    - 0.003
    - 0.006
    - 0.003
    latency_frames: 1
    dropout_probability: 0.05
    outlier_probability: 0.01
    outlier_distance:
    - 0.05
    - 0.5
    view_min:
    - -1.4
    - -3.6
    - -0.95
    view_max:
    - 1.4
    - 0.6
    - 1.5
    seed: 3964924996
  estimator:
    period: 0.016666666666666666
    delay: 0.00025
    measurement_std:
    - 0.003
    - 0.006
    - 0.003
    max_step: 0.002
    acceleration_psd: 0.01
    bounce_velocity_std: 0.03
    gate_probability: 0.999
    init_tolerance: 0.05
    max_speed: 25.0
    max_coast: 0.1
    reinit_rejections: 3
    init_velocity_std: 0.3
  predictor:
    period: 0.016666666666666666
    delay: 0.00025
    max_step: 0.05
    horizon: 2.0
    min_approach_speed: 0.1
  source: noisy
planner:
  plane:
    y: -0.15
    x_range:
    - -1.0
    - 1.0
    z_range:
    - -0.85
    - -0.1
  hit:
    tolerance: 0.002
    max_iterations: 12
    max_flight: 2.0
    fd_step: 0.001
    flight_step: 0.02
  ik:
    weights:
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 4.0
    - 4.0
    - 4.0
    position_tolerance: 0.001
    normal_tolerance: 0.002
    limit_margin: 0.1
    velocity_fraction: 0.9
    runway_time: 0.15
    solver: eq_2_7
    iterations: 8
    near_position: 0.15
    near_angle: 0.35
  clearance:
    link_margin: 0.01
    blade_margin: 0.01
    self_margin: 0.01
    samples: 9
    sample_step: 0.005
    rise: 0.15
    cap: 0.25
  strategy:
    seed: 3141116543
    targets_xy:
    - - -0.4
      - -2.6
    - - 0.0
      - -2.6
    - - 0.4
      - -2.6
    - - -0.4
      - -2.3
    - - 0.0
      - -2.3
    - - 0.4
      - -2.3
    net_heights:
    - -0.63
    - -0.58
    - -0.53
    kind: uniform
    reward: null
  stages:
    period: 0.002
    preparation_duration: 0.35
    hitting_duration_min: 0.25
    hitting_duration_max: 0.35
    finishing_duration: 0.35
    return_duration: 0.6
    replan_cutoff: 0.1
    replan_position: 0.005
    replan_time: 0.005
    replan_velocity: 0.05
    replan_attempts: 3
    miss_tolerance: 0.03
    adapt_lateral: true
    prepare_early: true
    waiting: central
    backswing: hit
    direct_when_late: true
    follow_through: 0.12
    cruise_ramp: 0.25
    rest_cruise: true
    prepare_by_time: true
    runway_from_hitting_stage: true
    prediction_dropout: 0.1
    readapt_period: 0.05
    readapt_position: 0.02
    readapt_attempts: 1
    feasibility:
      samples: 41
      speed_fraction: 0.95
      torque_fraction: 0.85
      time_resolution: 0.01
      max_duration: 4.0
    safety_margin: 0.005
    safety_lookahead: 0.03
    safety_period: 0.01
  adaptive:
    y_range:
    - -0.8
    - 0.1
    x_range:
    - -0.95
    - 0.95
    z_clearance: 0.06
    end_clearance: 0.1
    z_below_end: 0.25
    z_max: -0.1
    min_lead: 0.12
    coarse_step: 0.04
    fine_step: 0.01
    stroke_duration: 0.3
    min_stroke: 0.12
    min_approach: 0.1
    retry_period: 0.1
    miss_tolerance: 0.02
    replan_share: 0.1
    target_attempts: 8
  target_attempts: 8
controller:
  kp:
  - 400.0
  - 400.0
  - 400.0
  - 400.0
  - 400.0
  - 400.0
  - 400.0
  kd:
  - 40.0
  - 40.0
  - 40.0
  - 40.0
  - 40.0
  - 40.0
  - 40.0
  clamp_to_effort_limits: true
momp:
  library: null
  state: null
  meta_parameters: analytic
  hitting_point: path
  start: demonstrated
  duration: feasible
  duration_ratio: 0.8
  gating:
    width: 0.5
    prior_log_reward: -0.3
    prior_std_height: 1.0
    prior_std_local: 1.0
    noise_std: 2.0
    miss_distance: 5.0
    min_weight: 0.001
    prune_reward: 0.0820849986238988
    prune_weight: 0.5
    prune_after: 4.0
    prune_alone: 12.0
    spread_floor:
    - 0.05
    - 0.05
    - 0.05
    - 0.25
    - 0.25
    - 0.25
    - 0.05
    posterior: true
  crkr:
    width: 0.5
    ridge: 0.5
    max_points: 2000
    exploration: 1.0
  crkr_output_scale:
  - 0.05
  - 0.3
  - 0.005
  dmp_time_step: 0.002
  min_preparation: 0.1
  follow_through: 0.12
  replan_interval: 0.03
  retry: true
  retry_stroke: true
  abort_distance: 0.1
  abort_after: 3
seed: 0
