<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mirrorbot_bringup</name>
  <version>0.1.0</version>
  <description>MirrorBot bringup: launch files for the whole system (sim, teacher, language, student) and for a classroom of students, with the nodes' params files.</description>
  <maintainer email="mirrorbot@example.com">MirrorBot developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>mirrorbot_ros</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>launch_xml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
