// How `ppcm modes` and `ppcm path` report (docs/cli.md): JSON, and a text
// for people.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "ppcm/solvers/modes.hpp"
#include "ppcm/solvers/path.hpp"

namespace ppcm::cli {

nlohmann::ordered_json modes_json(const Model& model, const ModesResult& result);
std::string modes_text(const nlohmann::ordered_json& j);
nlohmann::ordered_json path_json(const Model& model, const PathResult& result);
std::string path_text(const nlohmann::ordered_json& j);

}  // namespace ppcm::cli
