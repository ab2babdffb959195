// How `ppcm forward` (and the equilibrium part of `ppcm inverse`) reports an
// equilibrium: the JSON keys of docs/cli.md and a text for people. A failed
// solve carries status and message, and null where an answer would be.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/solvers/forward_solve.hpp"

namespace ppcm::cli {

nlohmann::ordered_json forward_json(const Model& model, const ForwardResult& result);
std::string forward_text(const nlohmann::ordered_json& j);

}  // namespace ppcm::cli
