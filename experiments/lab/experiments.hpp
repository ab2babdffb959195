// The experiments of `ppcm experiment`, one file each (docs/cli.md; README,
// "Experiments"). Each takes the configuration and returns its tables,
// summary and claims; run_experiment (experiment.hpp) writes them.
#pragma once

#include "experiment.hpp"

namespace ppcm::experiments {

ExperimentOutcome run_redundancy(const ExperimentConfig& config);         // redundancy.cpp
ExperimentOutcome run_load_deflection(const ExperimentConfig& config);    // load_deflection.cpp
ExperimentOutcome run_variable_stiffness(const ExperimentConfig& config); // variable_stiffness.cpp
ExperimentOutcome run_reconfiguration(const ExperimentConfig& config);    // reconfiguration.cpp
ExperimentOutcome run_workspace(const ExperimentConfig& config);          // workspace.cpp
ExperimentOutcome run_convergence(const ExperimentConfig& config);        // convergence.cpp
ExperimentOutcome run_solvers(const ExperimentConfig& config);            // solvers.cpp

}  // namespace ppcm::experiments
