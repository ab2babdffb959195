# core: geometry and the model. Knows nothing of problems or solvers.
ppcm_add_library(ppcm_core core include
  src/se2.cpp
  src/default_model.cpp
  src/model_json.cpp
  src/limb_chain.cpp
  src/limb_kinematics.cpp
  src/configuration.cpp
  src/manipulator.cpp
)
target_link_libraries(ppcm_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)
