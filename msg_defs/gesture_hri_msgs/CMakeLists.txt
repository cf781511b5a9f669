cmake_minimum_required(VERSION 3.16)
project(gesture_hri_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)


rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GloveFrame.msg"
  "msg/HandFrame.msg"
  "msg/MotionState.msg"
  "msg/SegmentEvent.msg"
  "msg/GestureScores.msg"
  "msg/GestureDecision.msg"
  "msg/GroundTruth.msg"
  "msg/TaskState.msg"
  "msg/ServoStatus.msg"
  "srv/SaveImage.srv"
  "srv/SetObstacle.srv"
  DEPENDENCIES builtin_interfaces std_msgs
)

# The PyPI wheels of ROS 2 export imported targets whose include paths point
# into the machine that built the wheels (/opt/python/...). Those paths do not
# exist here and make CMake's generate step fail, so drop every include
# directory of an imported target that does not exist on this machine. In a
# regular ROS 2 install every path exists and this changes nothing.
get_property(imported_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(target ${imported_targets})
  get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
  if(dirs)
    set(kept "")
    foreach(dir ${dirs})
      if(EXISTS "${dir}" OR dir MATCHES "^\\$<")
        list(APPEND kept "${dir}")
      endif()
    endforeach()
    set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${kept}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
