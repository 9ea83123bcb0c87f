<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>tf2_msgs/TFMessage with the definition of ROS 2 Jazzy's tf2_msgs, for a ROS 2 from PyPI wheels that lacks it. Only the TFMessage message; scripts/setup.sh skips building this package where the system provides tf2_msgs.</description>
  <maintainer email="maintainers@soft-quad.dev">soft_quad maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
    <soft_quad_fallback>the system's tf2_msgs replaces it</soft_quad_fallback>
  </export>
</package>
