# A complete mimic plugin built out of tree against an installed mimic.
cmake_minimum_required(VERSION 3.22)
project(hello_plugin LANGUAGES CXX)

find_package(mimic 0.1 REQUIRED)       # gives mimic::sdk and mimic_add_plugin()
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)

mimic_add_plugin(hello_plugin
  SOURCES hello_estimator.cc
  LINK opencv_imgproc
  OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
