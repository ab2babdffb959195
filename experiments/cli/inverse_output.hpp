// How `ppcm inverse` reports: the inputs, the motor angles of the
// differential drive, the objective, and every key of `forward` for the
// equilibrium at those inputs, with the pose error. A point that does not
// meet the request is still shown when one exists, with meets_request false.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "ppcm/problems/inverse_objectives.hpp"
#include "ppcm/solvers/inverse_solve.hpp"

namespace ppcm::cli {

nlohmann::ordered_json inverse_json(const Model& model, const Wrench& load, const InverseObjective& objective,
                                    const InverseResult& result);
std::string inverse_text(const nlohmann::ordered_json& j);

}  // namespace ppcm::cli
