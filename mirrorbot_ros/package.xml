<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mirrorbot_ros</name>
  <version>0.1.0</version>
  <description>MirrorBot ROS 2 layer: the sim, teacher, language and student nodes, the topic contract, message conversion, bag record/play and the mirrorbot command.</description>
  <maintainer email="mirrorbot@example.com">MirrorBot developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>mirrorbot_sim</exec_depend>
  <exec_depend>mirrorbot_teacher</exec_depend>
  <exec_depend>mirrorbot_student</exec_depend>
  <exec_depend>mirrorbot_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- python3-*-pip: not in rosdep's base keys under these names; pip packages (pyproject.toml) -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
