<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hdd_tools</name>
  <version>0.1.0</version>
  <description>Tools of the HDD servo loop: the simulation engine (in-process and batch runs), rosbag2/MCAP I/O, evaluation (scorer, study, tuner, sweeps, reports) and ROS tooling (recorder, player, ros2 command fallback, graph runner, composed mode).</description>
  <maintainer email="maintainers@hdd-servo.example.org">HDD servo maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>hdd_interfaces</exec_depend>
  <exec_depend>hdd_common</exec_depend>
  <exec_depend>hdd_plant_pkg</exec_depend>
  <exec_depend>hdd_controller_pkg</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-websockets</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- From PyPI, without a rosdep key (rosdistro's rosdep/python.yaml has none; requirements/project.txt pins
       them): mcap, mcap-ros2-support (bags), control (margins), distributed, pyarrow (sweeps), foxglove-sdk (live
       view), zstandard, lz4 (compressed bag chunks), rosbags (tests). -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
