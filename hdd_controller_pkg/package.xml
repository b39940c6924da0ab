<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hdd_controller_pkg</name>
  <version>0.1.0</version>
  <description>RISE feedback + NN feedforward and PD track-following controllers for the HDD servo loop, as a ROS 2 node.</description>
  <maintainer email="maintainers@hdd-servo.example.org">HDD servo maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>hdd_interfaces</exec_depend>
  <exec_depend>hdd_common</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
