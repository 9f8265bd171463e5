# The serial_arm example: a mimic Robot plugin for a real arm over a serial port or TCP, and
# mimic_fake_arm (fake_arm.cc), a device that speaks the same protocol. Builds inside mimic's tree or out of tree
# against an installed mimic (find_package(mimic)).
cmake_minimum_required(VERSION 3.22)
project(serial_arm LANGUAGES CXX)

if(NOT TARGET mimic::sdk)
  find_package(mimic 0.1 REQUIRED)
  set(out OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
endif()

mimic_add_plugin(serial_arm
  SOURCES serial_arm.cc line_link.cc
  ${out})

add_executable(mimic_fake_arm fake_arm.cc)
target_link_libraries(mimic_fake_arm PRIVATE util)  # openpty
install(TARGETS mimic_fake_arm RUNTIME DESTINATION bin)
