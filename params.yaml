# Every parameter of the pipeline, with the schema's defaults (bcnav_pipeline/config/ documents
# each one and its unit). Layer a profile over it with --params, e.g. params/smoke.yaml.
suites:
  simple:
    train_world: simple_train
    test_world: simple_test
  urban:
    train_world: urban_train
    test_world: urban_test
sim:
  control_rate_hz: 10.0
  motion_model: kinematic
  robot:
    length_m: 0.99
    width_m: 0.67
    height_m: 0.39
    max_speed_mps: 1.0
    max_reverse_speed_mps: 0.0
    max_yaw_rate_radps: 1.5
    max_accel_mps2: 2.0
    max_yaw_accel_radps2: 4.0
  lidar:
    num_beams: 72
    max_range_m: 10.0
    noise_std_m: 0.0
    mount_height_m: 0.3
  semantic:
    num_segments: 72
    camera_hfov_deg: 120.0
    max_range_m: 10.0
    rays_per_segment: 2
    camera_mount_height_m: 0.35
  dynamic:
    physics_rate_hz: 240.0
    wheel_radius_m: 0.17775
    track_width_m: 1.5
    wheel_max_torque_nm: 60.0
features:
  stack_size: 2
  bearing_bins: 20
actions:
  num_waypoints: 9
  span_deg: 180.0
  radius_m: 2.0
nav:
  costmap:
    resolution_m: 0.05
    inflation_radius_m: 0.55
    cost_scaling_factor: 10.0
  local:
    sim_time_s: 1.5
    linear_samples: 7
    angular_samples: 15
    goal_tolerance_m: 0.25
    timeout_s: 15.0
    path_distance_bias: 1.0
    obstacle_cost_bias: 0.005
    heading_bias: 0.3
    footprint_padding_m: 0.03
    progress_timeout_s: 3.0
  global_planner:
    resolution_m: 0.1
    cost_weight: 3.0
  lookahead_m: 2.0
  waypoint_pass_through_m: 1.5
  goal_tolerance_m: 0.8
  max_decisions: 100
generate:
  episodes_per_suite: 200
  min_start_goal_distance_m: 4.0
  workers: 2
  seed: 0
ingest:
  source: scripted
  raw_dir: datasets/raw
  demos_per_task: 4
  eval_demos_per_task: 4
  seed: 0
  workers: 1
  max_speed_mps: 2.0
  max_jump_m: 0.5
  scripted:
    clearance_m: 1.5
    berth_spread_m: 0.5
    bend_slope: 0.5
    ordinary_clearance_m: 0.7
    speed_mps: 0.6
    speed_spread_mps: 0.1
    speed_jitter_mps: 0.08
    heading_jitter_rad: 0.05
    lateral_bias_m: 0.3
    lateral_wander_m: 0.6
    wander_correlation_s: 8.0
    reaction_lag_s: 0.3
    reaction_lag_spread_s: 0.3
    lookahead_m: 1.2
    goal_tolerance_m: 0.3
    max_duration_s: 300.0
    max_attempts: 5
segment:
  displacement_m: 2.0
  all_phases: true
augment:
  rotation_deg: 45.0
  enabled: true
  lateral_shift_m: 0.5
train:
  methods:
  - bc
  - bojarski
  - pfeiffer
  - bc_human_only
  - bc_separate
  seeds:
  - 0
  - 1
  - 2
  pretrain:
    epochs: 90
    batch_size: 9
    learning_rate: 0.001
    validation_fraction: 0.0
    max_control_frames_per_epoch: 3000
    mirror: false
  finetune:
    epochs: 50
    batch_size: 9
    learning_rate: 0.001
    validation_fraction: 0.0
    max_control_frames_per_epoch: 3000
    mirror: true
  num_threads: 1
  workers: 2
  checkpoint_every_epochs: 10
evaluate:
  trials_per_task: 50
  success_radius_m: 0.8
  max_decisions: 100
  start_jitter_m: 0.2
  start_yaw_jitter_rad: 0.1
  lidar_noise_std_m: 0.02
  seed: 0
  workers: 2
  methods:
  - bc
  - bojarski
  - pfeiffer
  - planner
  - bc_pretrain_only
  - bc_human_only
  - bc_masked
  - bc_separate
  - human_route
  decision_time_s: 4.0
  path_resample_points: 200
report:
  alpha: 0.05
  bootstrap_samples: 2000
  rollouts_per_method_in_map: 1
study:
  demo_counts:
  - 1
  - 2
  - 4
  - 8
  - 16
parallel:
  executor: process
  ray_address: null
