<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>soft_quad_sim</name>
  <version>0.1.0</version>
  <description>The soft quadruped (Sec. IV, Table II) in PyBullet and MuJoCo, the trial API and the sim node.</description>
  <maintainer email="maintainers@soft-quad.dev">soft_quad maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>soft_quad_core</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>soft_quad_msgs</exec_depend>
  <exec_depend>soft_quad_gait</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- PyPI-only: rosdep pip key for pybullet -->
  <exec_depend>python3-pybullet-pip</exec_depend>
  <!-- PyPI-only: rosdep pip key for mujoco (the second engine, SimConfig.engine = mujoco) -->
  <exec_depend>python3-mujoco-pip</exec_depend>
  <!-- video/GIF recording (sim node record_path) -->
  <exec_depend>python3-imageio-pip</exec_depend>
  <!-- the GIF of a replay (soft_quad_sim.replay), written with Pillow -->
  <exec_depend>python3-pillow-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yourdfpy-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
