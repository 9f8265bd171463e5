# Benchmarks (Google Benchmark). Run them all with bench/run; each prints median and spread.
add_executable(bench_host_start host_start.cc)
target_link_libraries(bench_host_start PRIVATE benchmark::benchmark)
if(TARGET mimic_test_good)
  add_dependencies(bench_host_start mimic mimic_test_good mimic_camera mimic_vision)
endif()
target_compile_definitions(bench_host_start PRIVATE
  MIMIC_EXE="$<TARGET_FILE:mimic>"
  MIMIC_BENCH_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  MIMIC_TEST_GOOD_DIR="${CMAKE_BINARY_DIR}/tests/plugins/good")

add_executable(bench_sim sim_bench.cc)
target_link_libraries(bench_sim PRIVATE mimic_sim_core benchmark::benchmark)
target_compile_definitions(bench_sim PRIVATE MIMIC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_nn nn_bench.cc)
target_link_libraries(bench_nn PRIVATE mimic::nn opencv_core opencv_dnn benchmark::benchmark)

add_executable(bench_ddpg ddpg_bench.cc)
target_link_libraries(bench_ddpg PRIVATE mimic_policy_core benchmark::benchmark)

add_executable(bench_plot_curves plot_curves.cc)
target_link_libraries(bench_plot_curves PRIVATE mimic_core)

# What the live view and the MCAP recording cost the loop (issue 23).
add_executable(bench_streams streams_bench.cc)
target_link_libraries(bench_streams PRIVATE mimic_core benchmark::benchmark Boost::headers Threads::Threads)
add_dependencies(bench_streams mimic_sim mimic_vision mimic_policy)
target_compile_definitions(bench_streams PRIVATE MIMIC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           MIMIC_PLUGIN_DIR="${MIMIC_PLUGIN_OUTPUT_DIR}")

add_executable(bench_loop loop_bench.cc)
target_link_libraries(bench_loop PRIVATE mimic_core benchmark::benchmark)
add_dependencies(bench_loop mimic_sim mimic_vision mimic_policy)
target_compile_definitions(bench_loop PRIVATE MIMIC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           MIMIC_PLUGIN_DIR="${MIMIC_PLUGIN_OUTPUT_DIR}")

# One control period of a six-servo arm on the fake bus at 1 Mbps wire timing (plugins/servo).
add_executable(bench_servo servo_bench.cc)
target_link_libraries(bench_servo PRIVATE mimic_servo_bus benchmark::benchmark)

# One sum over the ranks through the host's MPI job (issue 22): run it under mpirun.
if(MIMIC_MPI)
  add_executable(bench_collective collective_bench.cc)
  target_link_libraries(bench_collective PRIVATE mimic_host)
  target_include_directories(bench_collective PRIVATE ${PROJECT_SOURCE_DIR}/core)
endif()
