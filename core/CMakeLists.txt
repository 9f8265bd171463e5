# The host, in three parts (core/README.md):
#   host/      the mechanism: plugin loader, registry, pipeline parsing and validation, the stage
#              catalogue, the runner, run folders, the watchdog. It includes nothing of workflow/.
#   workflow/  the imitation workflow's stages (collect, train_estimator, demonstrate,
#              train_policy, evaluate, record, label, preview, exercise) and what they share.
#   cli/       the `mimic` program: registers the workflow's stages with the host, parses the
#              command line.
add_library(mimic_host STATIC
  host/component_set.cc
  host/describe.cc
  host/job.cc
  host/loader.cc
  host/pipeline.cc
  host/registry.cc
  host/run_folder.cc
  host/runner.cc
  host/stage.cc
  host/streams.cc
  host/text.cc
  host/validate.cc
  host/watchdog.cc
)
target_include_directories(mimic_host PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_definitions(mimic_host PRIVATE
  MIMIC_PLUGIN_DIR_FROM_BIN="${MIMIC_PLUGIN_DIR_FROM_BIN}")
target_link_libraries(mimic_host
  PUBLIC mimic::sdk yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json
  PRIVATE ${CMAKE_DL_LIBS})
if(MIMIC_MPI)
  # Only the host knows MPI (job.cc): plugins and stages see mimic/collective.h.
  target_compile_definitions(mimic_host PRIVATE MIMIC_MPI=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  target_link_libraries(mimic_host PRIVATE MPI::MPI_CXX)
endif()

find_package(JPEG REQUIRED)  # the camera streams' frames (workflow/jpeg.h)
add_library(mimic_workflow STATIC
  workflow/augment.cc
  workflow/episode_loop.cc
  workflow/episode_recorder.cc
  workflow/jpeg.cc
  workflow/loop_stage.cc
  workflow/loop_streams.cc
  workflow/labeling.cc
  workflow/overlay.cc
  workflow/plot.cc
  workflow/progress_record.cc
  workflow/recording.cc
  workflow/stages/collect.cc
  workflow/stages/demonstrate.cc
  workflow/stages/evaluate.cc
  workflow/stages/exercise.cc
  workflow/stages/label.cc
  workflow/stages/preview.cc
  workflow/stages/record.cc
  workflow/stages/train_estimator.cc
  workflow/stages/train_policy.cc
  workflow/stages/stages.cc
  workflow/ui/display.cc
)
target_include_directories(mimic_workflow PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_definitions(mimic_workflow PRIVATE
  MIMIC_PLUGIN_DIR_FROM_BIN="${MIMIC_PLUGIN_DIR_FROM_BIN}")
target_link_libraries(mimic_workflow
  PUBLIC mimic_host opencv_core opencv_imgproc
  PRIVATE JPEG::JPEG ${CMAKE_DL_LIBS})

# The stream bus's sinks (core/streams): the MCAP recording (zstd chunks, zlib's CRC32) and the
# Foxglove live view (Boost.Beast, header-only in Debian's libboost-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(ZLIB REQUIRED)
add_library(mimic_streams STATIC
  streams/foxglove_server.cc
  streams/mcap_writer.cc
  streams/run_streams.cc
)
target_include_directories(mimic_streams PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(mimic_streams
  PUBLIC mimic_host
  PRIVATE PkgConfig::ZSTD ZLIB::ZLIB Boost::headers Threads::Threads)

# `mimic export lerobot` (core/export): a small Parquet writer, MP4 through libavcodec. The
# encoder is a module loaded when a video is written (like mimic_highgui): FFmpeg's libraries
# linked into the host would add ~300 ms to every `mimic` start.
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavcodec libavformat libavutil libswscale)
add_library(mimic_export STATIC
  export/lerobot_export.cc
  export/mp4_writer.cc
  export/parquet_writer.cc
)
target_include_directories(mimic_export PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_definitions(mimic_export PRIVATE MIMIC_PLUGIN_DIR_FROM_BIN="${MIMIC_PLUGIN_DIR_FROM_BIN}")
target_link_libraries(mimic_export PUBLIC mimic_host opencv_core PRIVATE ${CMAKE_DL_LIBS})
add_library(mimic_video MODULE export/video_module.cc)
target_include_directories(mimic_video PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(mimic_video PRIVATE mimic::sdk opencv_core PkgConfig::FFMPEG)
set_target_properties(mimic_video PROPERTIES
  PREFIX "lib"
  LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/mimic"
  CXX_VISIBILITY_PRESET hidden
  INSTALL_RPATH "$ORIGIN/..")
install(TARGETS mimic_video LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}/mimic")

# What the tests and benchmarks link: both halves.
add_library(mimic_core INTERFACE)
target_link_libraries(mimic_core INTERFACE mimic_workflow mimic_streams mimic_export mimic_host)

# The HighGUI window of `mimic label` and `mimic record --preview`: a module the host loads only
# when it opens a window, so that no other command pays for Qt at start-up.
add_library(mimic_highgui MODULE workflow/ui/highgui_display.cc)
target_include_directories(mimic_highgui PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(mimic_highgui PRIVATE opencv_core opencv_highgui)
set_target_properties(mimic_highgui PROPERTIES
  PREFIX "lib"
  LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/mimic"
  CXX_VISIBILITY_PRESET hidden)
install(TARGETS mimic_highgui LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}/mimic")

add_library(mimic_cli STATIC cli/command_line.cc)
target_include_directories(mimic_cli PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(mimic_cli PUBLIC mimic_core CLI11::CLI11)

add_executable(mimic cli/main.cc)
target_link_libraries(mimic PRIVATE mimic_cli mimic_core CLI11::CLI11)
add_dependencies(mimic mimic_video)
set_target_properties(mimic PROPERTIES INSTALL_RPATH "$ORIGIN/${MIMIC_LIB_FROM_BIN}")
install(TARGETS mimic RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
