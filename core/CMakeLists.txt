# core: geometry and the model. Knows nothing of problems or solvers.
add_library(ppcm_core
  src/se2.cpp
  src/default_model.cpp
  src/model_json.cpp
  src/limb_chain.cpp
  src/limb_kinematics.cpp
  src/configuration.cpp
  src/manipulator.cpp
)
add_library(ppcm::core ALIAS ppcm_core)
target_include_directories(ppcm_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ppcm_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)
