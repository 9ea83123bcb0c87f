cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

# The TFMessage interface of ROS 2's tf2_msgs (geometry2), for machines whose ROS 2 comes
# from PyPI wheels without it. scripts/setup.sh skips this package where the system has the real one.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
