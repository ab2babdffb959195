// The small configuration the experiment tests share: the default model at
// n = 10, quick grids, a directory of its own under the temporary one.
#pragma once

#include <filesystem>
#include <string>

#include "experiment.hpp"
#include "ppcm/core/model.hpp"

namespace ppcm::experiments {

inline ExperimentConfig quick_config(const std::string& name) {
  ExperimentConfig c;
  c.model = default_model();
  c.model.discretization.segments = 10;
  c.out = std::filesystem::temp_directory_path() / ("ppcm_test_" + name);
  c.quick = true;
  return c;
}

}  // namespace ppcm::experiments
