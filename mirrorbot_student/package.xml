<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mirrorbot_student</name>
  <version>0.1.0</version>
  <description>MirrorBot student: multimodal codes, the Helmholtz-machine associator and HM+SOM models, bags, figures.</description>
  <maintainer email="mirrorbot@example.com">MirrorBot developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>mirrorbot_sim</exec_depend>
  <exec_depend>mirrorbot_teacher</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-dask</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
