// Reading, writing and checking model files (docs/model.md §12). Every refusal names
// the offending key, e.g. "links[1].length must be > 0 (got -0.2)".
#pragma once

#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "ppcm/core/model.hpp"

namespace ppcm {

// A model that cannot be used; what() names the key and the value.
struct ModelError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Parses and validates. Missing keys are errors (the printed default is the
// template), except `discretization.axial_compliance` (default false).
Model model_from_json(const nlohmann::json& j);
Model load_model_file(const std::string& path);  // throws ModelError (also for I/O and syntax)
// Written in the key order of docs/model.md §12: this is the template users copy.
nlohmann::ordered_json model_to_json(const Model& m);

// Throws ModelError when a constant is out of range (non-positive length,
// zero rail direction, empty limit range, segments outside 1..5000, ...).
// Rail directions are normalised by model_from_json; validate() only checks
// (and requires unit length, so that q stays a distance along the rail).
void validate(const Model& m);

}  // namespace ppcm
