cmake_minimum_required(VERSION 3.22)
project(mimic VERSION 0.1.0 DESCRIPTION "A robot arm learns to imitate a human hand" LANGUAGES CXX)

option(MIMIC_BUILD_TESTS "Build the test suite (CTest + GoogleTest)" ON)
option(MIMIC_BUILD_BENCH "Build the benchmarks in bench/ (Google Benchmark)" ON)
option(MIMIC_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
# libFuzzer targets (tests/fuzz); needs clang and libclang-rt-14-dev: tests/fuzz/run sets it up.
option(MIMIC_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only)" OFF)
# Off: measured no faster than Eigen's own kernels on the CNN's shapes (docs/RESULTS.md); needs
# libopenblas-dev, which scripts/setup does not install.
option(MIMIC_USE_OPENBLAS "Let Eigen hand mimic_nn's matrix products to OpenBLAS" OFF)
# `mpirun -np N mimic run PIPELINE`: data-parallel training over processes (core/host/job.h);
# needs libopenmpi-dev (scripts/deps.txt). Turned off, with a note, when MPI is not found.
option(MIMIC_MPI "Build the MPI job (mpirun -np N mimic run) when MPI is found" ON)
option(MIMIC_NATIVE "Compile the numeric code (mimic_nn) for this machine's CPU (-march=native)" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(GNUInstallDirs)

# One layout in the build tree and in an install prefix: bin/mimic, lib/libmimic_sdk.so,
# lib/mimic/plugins/*.so. The host finds its plugins relative to its own executable.
set(MIMIC_PLUGIN_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/mimic/plugins")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_BINDIR}")
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}")
set(MIMIC_PLUGIN_OUTPUT_DIR "${PROJECT_BINARY_DIR}/${MIMIC_PLUGIN_INSTALL_DIR}")
file(RELATIVE_PATH MIMIC_PLUGIN_DIR_FROM_BIN "/${CMAKE_INSTALL_BINDIR}" "/${MIMIC_PLUGIN_INSTALL_DIR}")
file(RELATIVE_PATH MIMIC_LIB_FROM_PLUGINS "/${MIMIC_PLUGIN_INSTALL_DIR}" "/${CMAKE_INSTALL_LIBDIR}")
file(RELATIVE_PATH MIMIC_LIB_FROM_BIN "/${CMAKE_INSTALL_BINDIR}" "/${CMAKE_INSTALL_LIBDIR}")

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(MIMIC_NATIVE)
  # One vector width for every target that uses Eigen (see sdk/CMakeLists.txt).
  add_compile_options(-march=native -Wno-maybe-uninitialized)
endif()
if(MIMIC_SANITIZE)
  # -Wmaybe-uninitialized gives false positives on std::variant under ASan (GCC 12).
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -Wno-maybe-uninitialized)
  add_link_options(-fsanitize=address,undefined)
endif()

if(MIMIC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MIMIC_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  # Every library is instrumented for coverage and checked by ASan + UBSan; the targets link
  # libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

# Dependencies: the design card's packages and Debian's well-kept helpers (docs/DEPENDENCIES.md).
find_package(Boost 1.74 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio highgui)
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
if(MIMIC_MPI)
  find_package(MPI COMPONENTS CXX)
  if(NOT MPI_CXX_FOUND)
    message(STATUS "MPI not found (libopenmpi-dev): building without it (MIMIC_MPI off)")
    set(MIMIC_MPI OFF)
  else()
    find_program(MIMIC_MPIEXEC NAMES mpirun mpiexec)
    message(STATUS "MPI ${MPI_CXX_VERSION}: mpirun -np N mimic run (MIMIC_MPI on)")
  endif()
endif()

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/sdk/cmake")
include(MimicPlugin)

add_subdirectory(sdk)
add_subdirectory(core)
add_subdirectory(plugins)
# The real-arm driver example ships as a plugin too (configs/arm_bringup.yaml uses it).
add_subdirectory(sdk/examples/serial_arm)

if(MIMIC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(MIMIC_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(MIMIC_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
