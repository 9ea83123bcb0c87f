<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>soft_quad_analysis</name>
  <version>0.1.0</version>
  <description>rosbag2 recorder for the soft_quad graph and offline analysis (summary, compare, plot, export).</description>
  <maintainer email="maintainers@soft-quad.dev">soft_quad maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>soft_quad_core</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- message packages of the default topics (the recorder imports them by name) -->
  <exec_depend>soft_quad_msgs</exec_depend>
  <exec_depend>soft_quad_core</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- PyPI-only libraries, rosdep pip keys (python3-<name>-pip convention; check they exist
       in rosdistro's python.yaml, else install with pip: rosbags, mcap, mcap-ros2-support) -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <test_depend>python3-websockets-pip</test_depend>
  <test_depend>python3-yourdfpy-pip</test_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- the tests read bags back with a second, independent reader -->
  <test_depend>python3-mcap-ros2-support-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
