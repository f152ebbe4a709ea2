# policy_node parameters: every default, as declared in remem_vla_ros/ros/policy_node.py
# (a test keeps them equal). Usage:
#   ros2 run remem_vla_ros policy_node --ros-args --params-file config/policy_node.yaml \
#     -p checkpoint:=DIR
policy_node:
  ros__parameters:
    checkpoint: ''
    instruction: ''
    cameras:
      names:
      - wrist
      - third_person
      topics:
      - /wrist_camera/color/image_raw
      - /third_person_camera/color/image_raw
      transports:
      - raw
      - raw
    joint_states_topic: /joint_states
    joint_prefix: ''
    trajectory_topic: /scaled_joint_trajectory_controller/joint_trajectory
    intervention_topic: ''
    gripper:
      command_topic: /gripper_controller/commands
      joint_name: robotiq_85_left_knuckle_joint
      closed_threshold_rad: 0.4
      state_hysteresis_rad: 0.1
      command_threshold: 0.5
      command_hysteresis: 0.2
      command_min_hold_s: 0.5
    execute_ticks: 1
    rebase_relative_chunks: true
    rate_hz: 0.0
    allow_rate_mismatch: false
    device: cpu
    torch_threads: 1
    ddim_steps: 0
    seed: 0
    draw_schedule_phase: false
    limits:
      max_velocity_rad_s: 1.0
      max_acceleration_rad_s2: 5.0
      max_jerk_rad_s3: 100.0
      max_start_deviation_rad: 0.3
      max_tracking_error_rad: 0.2
    smoothing:
      rate_hz: 50.0
      lookahead_s: 0.1
      first_point_s: 0.1
      # true when the UR driver's controller_manager runs on this machine (one clock): each
      # trajectory then runs on the schedule it was planned on, not from its receipt.
      stamp_trajectories: false
      compensate_latency: true
    observation:
      pair_by_stamp: true
    staleness:
      camera_max_age_s: 0.2
      joint_states_max_age_s: 0.1
    auto_start: false
    resume_episode: false
    persistence:
      path: ''
      enabled: false
    urdf_path: ''
    diagnostics:
      period_s: 1.0
    overrun_warn_ticks: 10
