# Tests: GoogleTest under CTest. Plugins are tested as real shared libraries, including
# deliberately broken ones; their paths reach the tests through generator expressions.
include(GoogleTest)

set(good_dir "${CMAKE_CURRENT_BINARY_DIR}/plugins/good")
set(shadow_dir "${CMAKE_CURRENT_BINARY_DIR}/plugins/shadow")
set(broken_dir "${CMAKE_CURRENT_BINARY_DIR}/plugins/broken")

mimic_add_plugin(mimic_test_good SOURCES plugins/good_plugin.cc LINK opencv_imgproc
                 OUTPUT_DIRECTORY "${good_dir}" NO_INSTALL)
mimic_add_plugin(mimic_test_shadow SOURCES plugins/shadow_plugin.cc
                 OUTPUT_DIRECTORY "${shadow_dir}" NO_INSTALL)
foreach(bad bad_abi_old bad_size registration_throws)
  mimic_add_plugin(${bad} SOURCES plugins/${bad}.cc OUTPUT_DIRECTORY "${broken_dir}" NO_INSTALL)
endforeach()
mimic_add_plugin(undefined_symbol SOURCES plugins/undefined_symbol.cc
                 OUTPUT_DIRECTORY "${broken_dir}" NO_INSTALL ALLOW_UNDEFINED)
add_library(no_descriptor MODULE plugins/no_descriptor.cc)
set_target_properties(no_descriptor PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY "${broken_dir}")
file(WRITE "${broken_dir}/not_elf.so" "this is a text file, not a shared object\n")
add_custom_target(mimic_test_plugins DEPENDS mimic_test_good mimic_test_shadow bad_abi_old bad_size
                  registration_throws undefined_symbol no_descriptor)

add_executable(mimic_tests
  streams_unit_test.cc
  dataset_test.cc
  image_io_test.cc
  loader_test.cc
  params_test.cc
  pipeline_test.cc
  preview_test.cc
  fault_test.cc
  fuzz_regressions_test.cc
  hostile_test.cc
  realworld_test.cc
  training_test.cc
  loop_test.cc
  onnx_test.cc
  imitation_cnn_test.cc
  ensemble_test.cc
  task_test.cc
  types_test.cc
  test_main.cc
)
target_link_libraries(mimic_tests PRIVATE mimic_core mimic::nn opencv_videoio GTest::gtest GTest::gmock Boost::headers Threads::Threads)
add_dependencies(mimic_tests mimic_test_plugins mimic mimic_camera mimic_opencv_camera mimic_vision mimic_onnx mimic_sim
                 mimic_policy)
target_compile_definitions(mimic_tests PRIVATE
  MIMIC_TEST_GOOD_PLUGIN="$<TARGET_FILE:mimic_test_good>"
  MIMIC_TEST_SHADOW_PLUGIN="$<TARGET_FILE:mimic_test_shadow>"
  MIMIC_TEST_GOOD_DIR="${good_dir}"
  MIMIC_TEST_SHADOW_DIR="${shadow_dir}"
  MIMIC_TEST_BROKEN_DIR="${broken_dir}"
  MIMIC_TEST_BAD_ABI="$<TARGET_FILE:bad_abi_old>"
  MIMIC_TEST_BAD_SIZE="$<TARGET_FILE:bad_size>"
  MIMIC_TEST_UNDEFINED="$<TARGET_FILE:undefined_symbol>"
  MIMIC_TEST_NO_DESCRIPTOR="$<TARGET_FILE:no_descriptor>"
  MIMIC_TEST_THROWS="$<TARGET_FILE:registration_throws>"
  MIMIC_TEST_NOT_ELF="${broken_dir}/not_elf.so"
  MIMIC_EXE="$<TARGET_FILE:mimic>"
  MIMIC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MIMIC_BUILTIN_PLUGIN_DIR="${MIMIC_PLUGIN_OUTPUT_DIR}")
gtest_discover_tests(mimic_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)

add_executable(mimic_arm_driver_tests arm_driver_test.cc test_main.cc)
target_include_directories(mimic_arm_driver_tests PRIVATE "${PROJECT_SOURCE_DIR}/sdk/examples/serial_arm")
target_link_libraries(mimic_arm_driver_tests PRIVATE mimic_core util GTest::gtest GTest::gmock)
add_dependencies(mimic_arm_driver_tests serial_arm mimic_camera)
target_compile_definitions(mimic_arm_driver_tests PRIVATE MIMIC_BUILTIN_PLUGIN_DIR="${MIMIC_PLUGIN_OUTPUT_DIR}")
gtest_discover_tests(mimic_arm_driver_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)

add_executable(mimic_cli_tests cli_test.cc)
target_link_libraries(mimic_cli_tests PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json)
add_dependencies(mimic_cli_tests mimic_test_plugins mimic mimic_camera mimic_vision mimic_onnx mimic_highgui serial_arm)
target_compile_definitions(mimic_cli_tests PRIVATE
  MIMIC_EXE="$<TARGET_FILE:mimic>"
  MIMIC_FAKE_ARM="$<TARGET_FILE:mimic_fake_arm>"
  MIMIC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MIMIC_TEST_GOOD_DIR="${good_dir}"
  MIMIC_TEST_BROKEN_DIR="${broken_dir}")
# 300 s: the kill-and-resume tests train a small CNN several times over; under the sanitizers on a
# loaded machine one took more than 120 s (19 s in Release at load 8).
gtest_discover_tests(mimic_cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

add_executable(mimic_hostile_cli_tests hostile_cli_test.cc)
target_link_libraries(mimic_hostile_cli_tests PRIVATE GTest::gtest_main GTest::gmock nlohmann_json::nlohmann_json)
add_dependencies(mimic_hostile_cli_tests mimic_test_plugins mimic mimic_camera mimic_opencv_camera mimic_vision)
target_compile_definitions(mimic_hostile_cli_tests PRIVATE
  MIMIC_EXE="$<TARGET_FILE:mimic>"
  MIMIC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MIMIC_TEST_GOOD_PLUGIN="$<TARGET_FILE:mimic_test_good>"
  MIMIC_TEST_GOOD_DIR="${good_dir}")
gtest_discover_tests(mimic_hostile_cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# Issue 20's data half: videos, resume records, dataset folders and exports (hostile_data_test.cc).
add_executable(mimic_hostile_data_tests hostile_data_test.cc)
target_link_libraries(mimic_hostile_data_tests PRIVATE GTest::gtest_main GTest::gmock nlohmann_json::nlohmann_json)
add_dependencies(mimic_hostile_data_tests mimic_test_plugins mimic mimic_camera mimic_vision mimic_video)
target_compile_definitions(mimic_hostile_data_tests PRIVATE
  MIMIC_EXE="$<TARGET_FILE:mimic>"
  MIMIC_TEST_GOOD_DIR="${good_dir}")
gtest_discover_tests(mimic_hostile_data_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# mimic label's real window under Xvfb, clicked by xdotool (skipped where either is missing).
add_test(NAME label_window_under_xvfb
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/label_window_test.sh" "$<TARGET_FILE:mimic>"
          "${CMAKE_CURRENT_BINARY_DIR}/label_window_test")
set_tests_properties(label_window_under_xvfb PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)

# Other people's readers of mimic's streams and files (tests/js, issue 23): @mcap/core,
# @foxglove/ws-protocol, hyparquet, installed from npm (package-lock.json) into the build tree by
# the fixture below, once per change of the lock file.
set(MIMIC_JS_DIR "${CMAKE_CURRENT_BINARY_DIR}/js")
foreach(f package.json package-lock.json schema_check.mjs read_mcap.mjs live_client.mjs stalled_client.mjs read_lerobot.mjs)
  configure_file("${CMAKE_CURRENT_SOURCE_DIR}/js/${f}" "${MIMIC_JS_DIR}/${f}" COPYONLY)
endforeach()
add_test(NAME js_readers_install
  COMMAND bash -c "command -v npm >/dev/null || { echo 'npm is missing: scripts/setup installs it'; exit 1; }; cmp -s package-lock.json node_modules/.mimic-lock || { npm ci --no-audit --no-fund && cp package-lock.json node_modules/.mimic-lock; }"
  WORKING_DIRECTORY "${MIMIC_JS_DIR}")
set_tests_properties(js_readers_install PROPERTIES TIMEOUT 600 FIXTURES_SETUP js_readers)
add_test(NAME streams_read_by_mcap_core_and_foxglove_client
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/streams_test.sh" "$<TARGET_FILE:mimic>" "${PROJECT_SOURCE_DIR}"
          "${MIMIC_JS_DIR}" "${CMAKE_CURRENT_BINARY_DIR}/streams_test")
set_tests_properties(streams_read_by_mcap_core_and_foxglove_client PROPERTIES TIMEOUT 300 FIXTURES_REQUIRED js_readers)
add_test(NAME lerobot_export_read_by_hyparquet
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/lerobot_test.sh" "$<TARGET_FILE:mimic>" "${PROJECT_SOURCE_DIR}"
          "${MIMIC_JS_DIR}" "${CMAKE_CURRENT_BINARY_DIR}/lerobot_test")
set_tests_properties(lerobot_export_read_by_hyparquet PROPERTIES TIMEOUT 300 FIXTURES_REQUIRED js_readers)

# The SDK as users get it: installed into a prefix, then an out-of-tree plugin built with
# find_package(mimic) and loaded by the installed host.
add_test(NAME sdk_install_and_out_of_tree_plugin
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh" "${PROJECT_BINARY_DIR}"
          "${PROJECT_SOURCE_DIR}" "${CMAKE_CURRENT_BINARY_DIR}/install_test")
set_tests_properties(sdk_install_and_out_of_tree_plugin PROPERTIES TIMEOUT 600)

add_executable(mimic_sim_tests sim_test.cc)
target_link_libraries(mimic_sim_tests PRIVATE mimic_sim_core GTest::gtest_main GTest::gmock)
target_compile_definitions(mimic_sim_tests PRIVATE MIMIC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(mimic_sim_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

add_executable(mimic_nn_tests nn_test.cc)
target_link_libraries(mimic_nn_tests PRIVATE mimic::nn GTest::gtest_main GTest::gmock)
gtest_discover_tests(mimic_nn_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)

# The imitate task alone: when its event counts (event_from).
add_executable(mimic_imitate_tests imitate_test.cc)
target_link_libraries(mimic_imitate_tests PRIVATE mimic_tasks_core GTest::gtest_main)
gtest_discover_tests(mimic_imitate_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)

add_executable(mimic_policy_tests policy_test.cc)
target_link_libraries(mimic_policy_tests PRIVATE mimic_policy_core GTest::gtest_main GTest::gmock)
gtest_discover_tests(mimic_policy_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# The servo arms (plugins/servo): bus layer and wire bytes; the drivers, their faults, calibration
# and the bring-up configs on the fake servo chains.
add_executable(mimic_servo_tests servo_bus_test.cc servo_arm_test.cc test_main.cc)
target_link_libraries(mimic_servo_tests PRIVATE mimic_servo_bus mimic_core GTest::gtest GTest::gmock)
add_dependencies(mimic_servo_tests mimic_servo mimic_camera)
target_compile_definitions(mimic_servo_tests PRIVATE
  MIMIC_BUILTIN_PLUGIN_DIR="${MIMIC_PLUGIN_OUTPUT_DIR}"
  MIMIC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MIMIC_SERVO_TOOL="$<TARGET_FILE:mimic_servo_tool>"
  MIMIC_FAKE_SERVOS="$<TARGET_FILE:mimic_fake_servos>")
add_dependencies(mimic_servo_tests mimic_servo_tool mimic_fake_servos)
gtest_discover_tests(mimic_servo_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180)
# `mimic check` of every config (cli_test) needs the servo plugin for the servo bring-up configs.
add_dependencies(mimic_cli_tests mimic_servo)

# Issue 19 through the mimic executable: divergence fails a run, `mimic check` finds missing
# URDF files, `exercise` on arms from URDF.
add_executable(mimic_urdf_cli_tests urdf_cli_test.cc)
target_link_libraries(mimic_urdf_cli_tests PRIVATE GTest::gtest_main GTest::gmock nlohmann_json::nlohmann_json)
add_dependencies(mimic_urdf_cli_tests mimic mimic_sim)
target_compile_definitions(mimic_urdf_cli_tests PRIVATE
  MIMIC_EXE="$<TARGET_FILE:mimic>"
  MIMIC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(mimic_urdf_cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)

# The six-joint push-button task in small (issue 17): DDPG with the heuristic's posture terms
# learns to follow the hand with all six joints (a loose bound; docs/RESULTS.md has the figure).
add_executable(mimic_sixdof_tests sixdof_test.cc test_main.cc)
target_link_libraries(mimic_sixdof_tests PRIVATE mimic_core GTest::gtest GTest::gmock)
add_dependencies(mimic_sixdof_tests mimic_test_plugins mimic_sim mimic_policy mimic_tasks)
target_compile_definitions(mimic_sixdof_tests PRIVATE
  MIMIC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MIMIC_TEST_GOOD_DIR="${good_dir}"
  MIMIC_BUILTIN_PLUGIN_DIR="${MIMIC_PLUGIN_OUTPUT_DIR}")
gtest_discover_tests(mimic_sixdof_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# MPI jobs (issue 22): `mpirun -np 2 --oversubscribe --allow-run-as-root mimic run`. In the
# sanitizer build too (MIMIC_MPI_SANITIZE_TESTS, on by default): the ranks run with every
# AddressSanitizer and UBSan check but leaks (mpi_test.cc's Mpirun says why).
option(MIMIC_MPI_SANITIZE_TESTS "Build and run the MPI tests in the sanitizer build (MIMIC_SANITIZE) too" ON)
if(MIMIC_MPI AND MIMIC_MPIEXEC AND (NOT MIMIC_SANITIZE OR MIMIC_MPI_SANITIZE_TESTS))
  add_executable(mimic_mpi_tests mpi_test.cc)
  target_link_libraries(mimic_mpi_tests PRIVATE GTest::gtest_main GTest::gmock nlohmann_json::nlohmann_json)
  add_dependencies(mimic_mpi_tests mimic mimic_camera mimic_vision mimic_policy mimic_sim mimic_tasks mimic_test_good)
  target_compile_definitions(mimic_mpi_tests PRIVATE MIMIC_EXE="$<TARGET_FILE:mimic>" MIMIC_MPIEXEC="${MIMIC_MPIEXEC}"
                             MIMIC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MIMIC_TEST_GOOD_DIR="${good_dir}")
  # Each test starts two processes on this machine's cores: one at a time.
  gtest_discover_tests(mimic_mpi_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE LABELS mpi)
endif()
