# Servo-bus arms: Feetech STS (SO-100, SO-101) and Dynamixel Protocol 2.0 (Koch, OpenMANIPULATOR-X,
# WidowX). mimic_servo_bus: packets, serial port, bus transactions, calibration and the fake
# servo chains (shared by the plugin, the tools, the tests and the bench); mimic_servo: the robot
# plugins feetech_arm and dynamixel_arm; mimic_fake_servos: a fake chain on a pseudo-terminal;
# mimic_servo_tool (installed as mimic_servo): scan, set-id, calibrate.
add_library(mimic_servo_bus STATIC
  src/packet.cc src/family.cc src/serial_port.cc src/servo_bus.cc src/fake_servo_bus.cc
  src/calibration.cc src/servo_arm.cc)
target_include_directories(mimic_servo_bus PUBLIC src)
target_link_libraries(mimic_servo_bus PUBLIC mimic::sdk PRIVATE yaml-cpp util Threads::Threads spdlog::spdlog)
set_target_properties(mimic_servo_bus PROPERTIES POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

mimic_add_plugin(mimic_servo SOURCES src/register.cc LINK mimic_servo_bus)

add_executable(mimic_fake_servos src/fake_servos_main.cc)
target_link_libraries(mimic_fake_servos PRIVATE mimic_servo_bus)
add_executable(mimic_servo_tool src/servo_tool_main.cc)
target_link_libraries(mimic_servo_tool PRIVATE mimic_servo_bus)
set_target_properties(mimic_servo_tool PROPERTIES OUTPUT_NAME mimic_servo)
install(TARGETS mimic_fake_servos mimic_servo_tool RUNTIME DESTINATION bin)
