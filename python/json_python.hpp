// nlohmann::json <-> Python objects, for the module: the CLI's JSON answers
// become dicts with numpy arrays, and Python dicts (a model, a guess) become
// the JSON the CLI reads.
#pragma once

#include <nlohmann/json.hpp>
#include <pybind11/pybind11.h>

namespace ppcm::python {

// Objects become dicts (key order kept), null None. A non-empty list of
// numbers becomes a 1-D numpy array, a list of equally long lists of numbers
// a 2-D array (int64 when every number is an integer, else float64); any
// other list stays a list.
pybind11::object to_python(const nlohmann::ordered_json& j);

// dict (str keys), list, tuple, numpy arrays and scalars, bool, int, float,
// str, None. Throws TypeError naming `what` and the offending type.
nlohmann::json to_json(pybind11::handle value, const std::string& what);

}  // namespace ppcm::python
