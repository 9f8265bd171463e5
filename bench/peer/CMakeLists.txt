# The libtorch peer (bench/peer/run builds it on its own; it is not part of mimic's build).
cmake_minimum_required(VERSION 3.22)
project(mimic_torch_peer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(Torch REQUIRED)
find_package(benchmark REQUIRED)
add_executable(bench_torch_peer torch_peer.cc)
target_link_libraries(bench_torch_peer PRIVATE ${TORCH_LIBRARIES} benchmark::benchmark)
