# problems: the equilibrium and inverse problems as residual, cost and
# constraint objects. Knows the model, nothing of any backend.
ppcm_add_library(ppcm_problems problems include
  src/forward_equilibrium.cpp
  src/energy_equilibrium.cpp
  src/equilibrium_analysis.cpp
  src/cantilever.cpp
  src/state_conversion.cpp
  src/inverse_equilibrium.cpp
  src/inverse_objectives.cpp
  src/compliance_sensitivity.cpp
  src/start_guess.cpp
  src/inverse_program.cpp
  src/equilibrium_shape.cpp
  src/wrench_chart.cpp
  src/chain_hessian.cpp
  src/limb_pencil.cpp
  src/reduced_energy_hessian.cpp
  src/limb_elimination.cpp
)
target_link_libraries(ppcm_problems PUBLIC ppcm::core)
