add_library(mimic_policy_core STATIC src/ddpg.cc src/explorers.cc src/replay_buffer.cc)
target_include_directories(mimic_policy_core PUBLIC src)
target_link_libraries(mimic_policy_core PUBLIC mimic::sdk mimic::nn Eigen3::Eigen)
set_target_properties(mimic_policy_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

mimic_add_plugin(mimic_policy SOURCES src/register.cc LINK mimic_policy_core)
