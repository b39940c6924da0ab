<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hdd_common</name>
  <version>0.1.0</version>
  <description>Shared helpers of the HDD servo loop. Pure Python: parameter specs, params files, saturation, simulated time, the jit switch. rclpy glue for the nodes: ros_runtime, ros_params, loop_transport, wire (these import rclpy).</description>
  <maintainer email="maintainers@hdd-servo.example.org">HDD servo maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>hdd_interfaces</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
