# bag2dataset profile: UR5 (Universal_Robots_ROS2_Driver) + Robotiq 2F-85 + two RealSense.
# These are bag2dataset's built-in defaults spelled out (a test keeps them equal): copy this
# file for another rig, change what differs, and pass it with --profile. CLI flags override it.

# Camera name -> topic, in the model's input order. Image or CompressedImage is detected from
# the bag. max_age_s: the newest frame at a grid time may be this old, else it is stale.
cameras:
  wrist:
    topic: /wrist_camera/color/image_raw
    max_age_s: 0.1
  third_person:
    topic: /third_person_camera/color/image_raw
    max_age_s: 0.1
joint_states_topic: /joint_states
# observation.state order; names may come in any order in the messages, extras are ignored.
joint_names:
- shoulder_pan_joint
- shoulder_lift_joint
- elbow_joint
- wrist_1_joint
- wrist_2_joint
- wrist_3_joint
joint_states_max_age_s: 0.05
# Binary gripper state (0 open, 1 closed): a joint in joint_states with a threshold and
# hysteresis (closes above threshold + h/2, opens below threshold - h/2), or instead a command
# topic (set joint: null and command_topic: /gripper_controller/commands).
gripper:
  joint: robotiq_85_left_knuckle_joint
  threshold: 0.4
  hysteresis: 0.1
  command_topic: null
  max_age_s: .inf
# Instruction: --instruction, else a sidecar (instruction.txt in the bag directory or
# <bag file>.instruction.txt), else the first std_msgs/String on instruction_topic, else this.
instruction: null
instruction_topic: /instruction
# Each message on this topic starts a new episode (null: one bag = one episode).
episode_marker_topic: null
# std_msgs/Bool: True while the expert (a teleoperator taking over, or gen-demos --takeover's
# scripted expert) drives, False while the policy does. Each frame's is_expert_action column is
# the last value before it (False before the first message); a bag without the topic is all
# expert. Training gives the policy's frames no action loss (train policy_action_weight).
intervention_topic: /intervention
fps: 10.0
image_size: 256
image_format: jpeg
jpeg_quality: 95
# header: message header stamps (capture time); receive: when the bag recorded the message.
time_source: header
# What a stale stretch does: cut (keep the longest fresh stretch), drop the episode, or fail.
on_stale: cut
robot_type: ur5_robotiq_2f85
