# mimic_add_plugin(<name> SOURCES <src>... [LINK <lib>...] [OUTPUT_DIRECTORY <dir>]
#                  [INSTALL_DESTINATION <dir>] [NO_INSTALL] [ALLOW_UNDEFINED])
#
# Builds a mimic plugin: a MODULE library <name>.so (no "lib" prefix) with hidden visibility,
# linked to mimic::sdk. Inside mimic's own tree it lands next to the host's other plugins, so
# `mimic` finds it with no variable set; out of tree it lands in OUTPUT_DIRECTORY (default: the
# build folder) and is installed to INSTALL_DESTINATION (default: lib/mimic/plugins), a folder
# you pass to `mimic --plugin-path` or MIMIC_PLUGIN_PATH.
function(mimic_add_plugin name)
  cmake_parse_arguments(ARG "NO_INSTALL;ALLOW_UNDEFINED" "OUTPUT_DIRECTORY;INSTALL_DESTINATION"
                        "SOURCES;LINK" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "mimic_add_plugin(${name}): SOURCES is empty")
  endif()
  add_library(${name} MODULE ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE mimic::sdk ${ARG_LINK})
  set_target_properties(${name} PROPERTIES
    PREFIX ""
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  # Catch a missing symbol when the plugin is linked, not when a user loads it. (Not under the
  # sanitizers, whose runtime symbols a shared object leaves to the executable.)
  if(NOT ARG_ALLOW_UNDEFINED AND NOT MIMIC_SANITIZE AND NOT MIMIC_FUZZ)
    target_link_options(${name} PRIVATE "LINKER:-z,defs")
  endif()

  if(ARG_OUTPUT_DIRECTORY)
    set(out "${ARG_OUTPUT_DIRECTORY}")
  elseif(DEFINED MIMIC_PLUGIN_OUTPUT_DIR)
    set(out "${MIMIC_PLUGIN_OUTPUT_DIR}")
  else()
    set(out "${CMAKE_CURRENT_BINARY_DIR}")
  endif()
  set_target_properties(${name} PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${out}")

  if(DEFINED MIMIC_LIB_FROM_PLUGINS)
    # In mimic's tree: the installed plugin finds libmimic_sdk in ../../ (lib/).
    set_target_properties(${name} PROPERTIES INSTALL_RPATH "$ORIGIN/${MIMIC_LIB_FROM_PLUGINS}")
  endif()
  if(NOT ARG_NO_INSTALL)
    if(ARG_INSTALL_DESTINATION)
      set(dest "${ARG_INSTALL_DESTINATION}")
    else()
      set(dest "lib/mimic/plugins")
      if(DEFINED MIMIC_PLUGIN_INSTALL_DIR)
        set(dest "${MIMIC_PLUGIN_INSTALL_DIR}")
      endif()
    endif()
    install(TARGETS ${name} LIBRARY DESTINATION "${dest}")
  endif()
endfunction()
