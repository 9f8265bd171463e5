# libmimic_sdk: the interfaces, shared types, parameters and registration every plugin uses.
configure_file(version.h.in "${CMAKE_CURRENT_BINARY_DIR}/include/mimic/version.h" @ONLY)

add_library(mimic_sdk SHARED
  src/collective.cc
  src/csv.cc
  src/dataset.cc
  src/demonstration.cc
  src/observation.cc
  src/files.cc
  src/image_io.cc
  src/interfaces.cc
  src/params.cc
  src/progress.cc
  src/types.cc
)
add_library(mimic::sdk ALIAS mimic_sdk)
set_target_properties(mimic_sdk PROPERTIES
  OUTPUT_NAME mimic_sdk
  EXPORT_NAME sdk
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(mimic_sdk PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>"
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>"
  "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_compile_features(mimic_sdk PUBLIC cxx_std_17)
target_compile_definitions(mimic_sdk PUBLIC BOOST_DLL_USE_STD_FS)
find_package(PNG REQUIRED)
target_link_libraries(mimic_sdk PUBLIC Boost::headers opencv_core
                                PRIVATE PNG::PNG nlohmann_json::nlohmann_json)

# libmimic_nn: the small neural-network library (layers, losses, Adam, weights files) that the
# imitation CNN and the DDPG policy share, and plugin authors may reuse.
add_library(mimic_nn SHARED
  src/nn/bf16.cc
  src/nn/blob_file.cc
  src/nn/dnnl_backend.cc
  src/nn/inference.cc
  src/nn/layers.cc
  src/nn/layouts.cc
  src/nn/network.cc
  src/nn/onnx.cc
  src/nn/train.cc
)
add_library(mimic::nn ALIAS mimic_nn)
# Adam's square roots vectorised: without it GCC keeps a scalar sqrtss per weight (errno on a
# negative argument, which a second moment never is), 7% of a training step.
set_source_files_properties(src/nn/train.cc PROPERTIES COMPILE_OPTIONS -fno-math-errno)
set_target_properties(mimic_nn PROPERTIES OUTPUT_NAME mimic_nn EXPORT_NAME nn
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_link_libraries(mimic_nn PUBLIC mimic_sdk Eigen3::Eigen)
# OpenMP (GCC's libgomp) shares a batch's samples among threads in Conv2d (Network::SetThreads).
# Eigen's own OpenMP use inside matrix products stays off (EIGEN_DONT_PARALLELIZE): the layers
# choose where threads go, and DDPG's small products would only pay for waking them.
find_package(OpenMP REQUIRED COMPONENTS CXX)
target_link_libraries(mimic_nn PRIVATE OpenMP::OpenMP_CXX)
# oneDNN (Debian's libdnnl-dev): the convolutions and products behind the layers, with its own
# run-time CPU dispatch (AVX2, AVX-512, AVX512_BF16, AMX); mimic/nn/kernels.h, docs/DEPENDENCIES.md.
# Found by hand: Debian's dnnl-config.cmake also asks for the OpenCL headers and loader (its GPU
# runtime), which mimic never uses.
find_path(MIMIC_DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.hpp REQUIRED)
find_library(MIMIC_DNNL_LIBRARY NAMES dnnl REQUIRED)
target_include_directories(mimic_nn PRIVATE ${MIMIC_DNNL_INCLUDE_DIR})
target_link_libraries(mimic_nn PRIVATE ${MIMIC_DNNL_LIBRARY})
target_compile_definitions(mimic_nn PRIVATE EIGEN_DONT_PARALLELIZE)
if(MIMIC_NATIVE)
  # PUBLIC: every translation unit that shares Eigen objects with mimic_nn must agree on the
  # vector width (Eigen's allocation alignment depends on it), in this tree and out of it.
  target_compile_options(mimic_nn PUBLIC -march=native)
endif()
target_compile_options(mimic_nn PRIVATE -Wno-maybe-uninitialized)  # GCC 12 on Eigen's AVX-512
# Eigen packs the operands of every matrix product into scratch blocks, on the stack up to this
# size and from malloc beyond it. The CNN's blocks are 150-400 KB: from malloc, glibc serves them
# by mmap and munmap each product (page faults every time) until its adaptive threshold has
# risen, which made a convolution 3-4x slower in a process that had not yet freed a large block
# (measured with bench_nn's BM_Layer: 48,000 page faults against 1,000). 2 MB stays far below
# any thread's stack (8 MB here). PUBLIC for the same reason as -march: one definition of Eigen's
# templates in every translation unit that shares them.
target_compile_definitions(mimic_nn PUBLIC EIGEN_STACK_ALLOCATION_LIMIT=2097152)
if(MIMIC_USE_OPENBLAS)
  # Eigen hands its large matrix products to OpenBLAS (measured: docs/RESULTS.md).
  find_library(OPENBLAS_LIBRARY NAMES openblas REQUIRED)
  target_compile_definitions(mimic_nn PRIVATE EIGEN_USE_BLAS MIMIC_NN_OPENBLAS)
  target_link_libraries(mimic_nn PRIVATE ${OPENBLAS_LIBRARY})
endif()

include(CMakePackageConfigHelpers)
install(TARGETS mimic_sdk mimic_nn EXPORT mimicTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/mimic "${CMAKE_CURRENT_BINARY_DIR}/include/mimic"
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(MIMIC_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/mimic")
install(EXPORT mimicTargets NAMESPACE mimic:: DESTINATION ${MIMIC_CMAKE_DIR})
configure_package_config_file(cmake/mimicConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/mimicConfig.cmake"
  INSTALL_DESTINATION ${MIMIC_CMAKE_DIR}
  PATH_VARS MIMIC_PLUGIN_INSTALL_DIR CMAKE_INSTALL_BINDIR)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/mimicConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES
  "${CMAKE_CURRENT_BINARY_DIR}/mimicConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/mimicConfigVersion.cmake"
  cmake/MimicPlugin.cmake
  DESTINATION ${MIMIC_CMAKE_DIR})
