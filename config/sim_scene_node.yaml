# sim_scene_node parameters: every default, as declared in remem_vla_ros/ros/sim_scene_node.py
# (a test keeps them equal). task, seed and task_options can be changed at run time
# (ros2 param set) and apply at the next ~/reset.
sim_scene_node:
  ros__parameters:
    task: spatial
    seed: 0
    task_options:
    - ''
    rate_hz: 30.0
    cameras:
      wrist_topic: /wrist_camera/color/image_raw
      third_person_topic: /third_person_camera/color/image_raw
    joint_states_topic: /joint_states
    gripper:
      joint_name: robotiq_85_left_knuckle_joint
      closed_threshold_rad: 0.4
    urdf_path: ''
