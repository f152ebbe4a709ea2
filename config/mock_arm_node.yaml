# mock_arm_node parameters (ros2 run remem_vla_ros mock_arm_node --ros-args --params-file ...).
# The schema with descriptions and ranges is PARAMETERS in remem_vla_ros/ros/mock_arm_node.py;
# `mock_arm_node --help` prints it. test/ros/test_parameters.py keeps this file equal to it.
mock_arm_node:
  ros__parameters:
    urdf_path: ''
    joint_prefix: ''
    home_positions_rad: [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
    control:
      rate_hz: 125.0
      interpolate_from_desired_state: true
      servo_delay_cycles: 2
    limits:
      velocity_scale: 1.0
    gripper:
      joint_name: robotiq_85_left_knuckle_joint
      closed_position_rad: 0.7929
      closing_time_s: 0.6
    diagnostics:
      period_s: 1.0
