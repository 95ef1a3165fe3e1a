cmake_minimum_required(VERSION 3.8)
project(preshape_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)
find_package(shape_msgs REQUIRED)
find_package(moveit_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/DigitContact.msg"
  "msg/GraspList.msg"
  "msg/GraspPlan.msg"
  "msg/PlanAttempt.msg"
  "msg/PlannedGrasp.msg"
  "msg/SceneObject.msg"
  "msg/StageTiming.msg"
  "msg/SurfacePatch.msg"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs trajectory_msgs shape_msgs moveit_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
