cmake_minimum_required(VERSION 3.8)
project(hdd_interfaces)

find_package(ament_cmake REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(action_msgs REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Measurement.msg"
  "msg/VcmCommand.msg"
  "msg/PlantState.msg"
  "msg/ControllerState.msg"
  "msg/FaultEvent.msg"
  "action/Seek.action"
  DEPENDENCIES builtin_interfaces action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
