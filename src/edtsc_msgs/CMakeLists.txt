cmake_minimum_required(VERSION 3.16)
project(edtsc_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/DriverInput.msg"
  "msg/WheelSpeeds.msg"
  "msg/MotorFeedback.msg"
  "msg/MotorVoltage.msg"
  "msg/MotorCurrent.msg"
  "msg/TractionEstimate.msg"
  "msg/LateralEstimate.msg"
  "msg/YawControl.msg"
  "msg/SlipControl.msg"
  "msg/FisOutput.msg"
  "msg/VehicleState.msg"
  "msg/StepTiming.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
