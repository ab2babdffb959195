#include "json_python.hpp"

#include <algorithm>
#include <cstdint>

#include <pybind11/numpy.h>

namespace py = pybind11;

namespace ppcm::python {

using ojson = nlohmann::ordered_json;

namespace {

bool is_number(const ojson& j) { return j.is_number(); }  // bool is not a number in nlohmann::json

// The shape of a numeric list: {n} or {n, m}, or empty when it is not one.
std::vector<py::ssize_t> numeric_shape(const ojson& a) {
  if (a.empty()) return {};
  if (std::all_of(a.begin(), a.end(), is_number)) return {static_cast<py::ssize_t>(a.size())};
  const size_t cols = a.front().is_array() ? a.front().size() : 0;
  if (cols == 0) return {};
  for (const auto& row : a)
    if (!row.is_array() || row.size() != cols || !std::all_of(row.begin(), row.end(), is_number)) return {};
  return {static_cast<py::ssize_t>(a.size()), static_cast<py::ssize_t>(cols)};
}

template <typename T>
py::array numeric_array(const ojson& a, const std::vector<py::ssize_t>& shape) {
  py::array_t<T> out(shape);
  T* data = out.mutable_data();
  if (shape.size() == 1)
    for (const auto& v : a) *data++ = v.get<T>();
  else
    for (const auto& row : a)
      for (const auto& v : row) *data++ = v.get<T>();
  return std::move(out);
}

bool all_integers(const ojson& a) {
  for (const auto& v : a) {
    if (v.is_array() && !all_integers(v)) return false;
    if (v.is_number_float()) return false;
  }
  return true;
}

}  // namespace

py::object to_python(const ojson& j) {
  switch (j.type()) {
    case ojson::value_t::null: return py::none();
    case ojson::value_t::boolean: return py::bool_(j.get<bool>());
    case ojson::value_t::number_integer: return py::int_(j.get<std::int64_t>());
    case ojson::value_t::number_unsigned: return py::int_(j.get<std::uint64_t>());
    case ojson::value_t::number_float: return py::float_(j.get<double>());
    case ojson::value_t::string: return py::str(j.get<std::string>());
    case ojson::value_t::object: {
      py::dict d;
      for (const auto& [key, value] : j.items()) d[py::str(key)] = to_python(value);
      return std::move(d);
    }
    case ojson::value_t::array: {
      const auto shape = numeric_shape(j);
      if (!shape.empty()) return all_integers(j) ? numeric_array<std::int64_t>(j, shape) : numeric_array<double>(j, shape);
      py::list l;
      for (const auto& v : j) l.append(to_python(v));
      return std::move(l);
    }
    default: throw py::type_error("unexpected JSON value of type " + std::string(j.type_name()));
  }
}

nlohmann::json to_json(py::handle value, const std::string& what) {
  if (value.is_none()) return nullptr;
  // bool before int: Python's bool is an int.
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>();
  if (py::isinstance<py::int_>(value)) return value.cast<std::int64_t>();
  if (py::isinstance<py::float_>(value)) return value.cast<double>();
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (py::isinstance<py::dict>(value)) {
    nlohmann::json o = nlohmann::json::object();
    for (const auto& [key, item] : value.cast<py::dict>()) {
      if (!py::isinstance<py::str>(key))
        throw py::type_error(what + ": keys must be str (got " + std::string(py::str(py::type::of(key).attr("__name__"))) + ")");
      const std::string k = key.cast<std::string>();
      o[k] = to_json(item, what + "." + k);
    }
    return o;
  }
  // numpy arrays and scalars: through their Python values.
  if (py::isinstance<py::array>(value) || py::hasattr(value, "dtype")) return to_json(value.attr("tolist")(), what);
  if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value)) {
    nlohmann::json a = nlohmann::json::array();
    size_t i = 0;
    for (const auto& item : value) a.push_back(to_json(item, what + "[" + std::to_string(i++) + "]"));
    return a;
  }
  throw py::type_error(what + ": cannot be written as JSON (got " +
                       std::string(py::str(py::type::of(value).attr("__name__"))) + ")");
}

}  // namespace ppcm::python
