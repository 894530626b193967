cmake_minimum_required(VERSION 3.20)
project(feed_msgs)

# The ROS 2 interface package of the feed axis. The same msg/ and action/ files are embedded in the Rust
# crate of this directory (Cargo.toml), so both sides share one definition.

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ReferenceProfile.msg"
  "msg/DriveCommand.msg"
  "msg/ControllerState.msg"
  "action/DrillCycle.action"
  DEPENDENCIES std_msgs builtin_interfaces action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
