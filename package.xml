<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>remem_vla_ros</name>
  <version>0.1.0</version>
  <description>
    ReMem-VLA (a vision-language-action policy with dual-level recurrent memory) on a UR5 in
    closed loop: bag-to-dataset conversion, training, a policy node, and a Pinocchio mock UR5.
  </description>
  <maintainer email="remem-vla-ros@example.com">remem_vla_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <!-- Python dependencies with rosdep keys. torch, transformers, tokenizers, ruckig, rosbags,
       mcap, safetensors and pyarrow have no rosdep key on Ubuntu 24.04: README.md installs them
       with pip (setup.py lists them). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>example-robot-data</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
