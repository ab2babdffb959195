// How `ppcm stiffness-range` reports: per direction the least and the
// greatest stiffness with the inputs that reach them (INTERFACE keys), and
// on request every stable sampled equilibrium.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "ppcm/solvers/stiffness_range.hpp"

namespace ppcm::cli {

nlohmann::ordered_json stiffness_range_json(const Model& model, const Pose& pose, const Wrench& load,
                                            const StiffnessRangeResult& result, bool with_samples);
std::string stiffness_range_text(const nlohmann::ordered_json& j);

}  // namespace ppcm::cli
