# The host: plugin loading, pipeline validation, stages, run folders, and the `mimic` CLI.
add_library(mimic_core STATIC
  src/component_set.cc
  src/augment.cc
  src/demonstration.cc
  src/describe.cc
  src/imitation_loop.cc
  src/labeling.cc
  src/loader.cc
  src/overlay.cc
  src/pipeline.cc
  src/plot.cc
  src/recording.cc
  src/registry.cc
  src/run_folder.cc
  src/runner.cc
  src/stages/collect.cc
  src/stages/demonstrate.cc
  src/stages/evaluate.cc
  src/stages/exercise.cc
  src/stages/label.cc
  src/stages/preview.cc
  src/stages/record.cc
  src/stages/train_estimator.cc
  src/stages/train_policy.cc
  src/stages/stages.cc
  src/text.cc
  src/ui/display.cc
  src/validate.cc
  src/watchdog.cc
)
target_include_directories(mimic_core PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_compile_definitions(mimic_core PRIVATE
  MIMIC_PLUGIN_DIR_FROM_BIN="${MIMIC_PLUGIN_DIR_FROM_BIN}")
target_link_libraries(mimic_core
  PUBLIC mimic::sdk yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json opencv_core
         opencv_imgproc
  PRIVATE ${CMAKE_DL_LIBS})

# The HighGUI window of `mimic label` and `mimic record --preview`: a module the host loads only
# when it opens a window, so that no other command pays for Qt at start-up.
add_library(mimic_highgui MODULE ui/highgui_display.cc)
target_include_directories(mimic_highgui PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(mimic_highgui PRIVATE opencv_core opencv_highgui)
set_target_properties(mimic_highgui PROPERTIES
  PREFIX "lib"
  LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/mimic"
  CXX_VISIBILITY_PRESET hidden)
install(TARGETS mimic_highgui LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}/mimic")

add_executable(mimic src/main.cc)
target_link_libraries(mimic PRIVATE mimic_core CLI11::CLI11)
set_target_properties(mimic PROPERTIES INSTALL_RPATH "$ORIGIN/${MIMIC_LIB_FROM_BIN}")
install(TARGETS mimic RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
