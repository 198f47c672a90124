cmake_minimum_required(VERSION 3.8)
project(tf_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/BeaconFrame.msg"
  "msg/AccelCommand.msg"
  "msg/WorldState.msg"
  "msg/Metrics.msg"
  "msg/RunEvent.msg"
  "msg/EntryExit.msg"
  "srv/RequestEntry.srv"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)

ament_package()
