// Model files (docs/model.md §12). Reading checks the shape and types of the JSON at
// each key path; validate() checks the values. Both put the key path and the
// offending value in the message, so the command line can print it as is.
#include "ppcm/core/model_json.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>

namespace ppcm {
namespace {

using json = nlohmann::json;

[[noreturn]] void fail(const std::string& message) { throw ModelError(message); }

// Shortest text that reads back to the same double: "-0.2", not "-0.20000000000000001".
std::string fmt(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[40];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

std::string fmt(const Eigen::Vector2d& v) { return "[" + fmt(v.x()) + ", " + fmt(v.y()) + "]"; }
std::string fmt(const Range& r) { return "[" + fmt(r.min) + ", " + fmt(r.max) + "]"; }

std::string show_untruncated(const json& v) {
  if (v.is_number()) return fmt(v.get<double>());  // also shows NaN, which dump() prints as null
  if (v.is_array()) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + show_untruncated(v[i]);
    return s + "]";
  }
  return v.dump();
}

// The offending value as it appears in a message; a whole sub-tree is cut short.
std::string show(const json& v) {
  std::string s = show_untruncated(v);
  return s.size() <= 80 ? s : s.substr(0, 77) + "...";
}

std::string key_path(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}
std::string index_path(const std::string& parent, std::size_t i) {
  return parent + "[" + std::to_string(i) + "]";
}

// --- reading: shape and types -------------------------------------------

// Refuses keys outside `allowed`: a misspelt optional key would otherwise be
// ignored silently and its default used.
void check_object(const json& j, const std::string& path, std::initializer_list<const char*> allowed) {
  if (!j.is_object())
    fail((path.empty() ? std::string("a model") : path) + " must be a JSON object (got " + show(j) + ")");
  for (const auto& item : j.items()) {
    bool known = false;
    for (const char* k : allowed) known = known || item.key() == k;
    if (!known) fail("unknown key '" + key_path(path, item.key()) + "'");
  }
}

const json& member(const json& obj, const std::string& path, const char* key) {
  auto it = obj.find(key);
  if (it == obj.end()) fail("missing key '" + key_path(path, key) + "'");
  return *it;
}

double number(const json& v, const std::string& path) {
  if (!v.is_number()) fail(path + " must be a number (got " + show(v) + ")");
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(path + " must be finite (got " + show(v) + ")");
  return d;
}

double number_at(const json& obj, const std::string& path, const char* key) {
  return number(member(obj, path, key), key_path(path, key));
}

// An array of exactly n entries; `what` describes it for the message.
const json& fixed_array(const json& v, const std::string& path, std::size_t n, const char* what) {
  if (!v.is_array() || v.size() != n) fail(path + " must be " + what + " (got " + show(v) + ")");
  return v;
}

Eigen::Vector2d point(const json& v, const std::string& path) {
  const json& a = fixed_array(v, path, 2, "[x, y]");
  return {number(a[0], index_path(path, 0)), number(a[1], index_path(path, 1))};
}

Range range(const json& v, const std::string& path) {
  const json& a = fixed_array(v, path, 2, "[min, max]");
  return {number(a[0], index_path(path, 0)), number(a[1], index_path(path, 1))};
}

StripProperties read_strip(const json& j, const std::string& path) {
  check_object(j, path, {"length", "width", "thickness", "youngs_modulus"});
  StripProperties s;
  s.length = number_at(j, path, "length");
  s.width = number_at(j, path, "width");
  s.thickness = number_at(j, path, "thickness");
  s.youngs_modulus = number_at(j, path, "youngs_modulus");
  return s;
}

const char* const kSegmentsRule = "discretization.segments must be an integer from 1 to 5000";

// --- validation: values ----------------------------------------------------

void check_finite(double v, const std::string& path) {
  if (!std::isfinite(v)) fail(path + " must be finite (got " + fmt(v) + ")");
}
void check_finite(const Eigen::Vector2d& v, const std::string& path) {
  if (!v.allFinite()) fail(path + " must be finite (got " + fmt(v) + ")");
}
void check_positive(double v, const std::string& path) {
  check_finite(v, path);
  if (!(v > 0)) fail(path + " must be > 0 (got " + fmt(v) + ")");
}
void check_range(const Range& r, const std::string& path) {
  if (!std::isfinite(r.min) || !std::isfinite(r.max)) fail(path + " must be finite (got " + fmt(r) + ")");
  if (!(r.min < r.max)) fail(path + " must be [min, max] with min < max (got " + fmt(r) + ")");
}

bool same_strip(const StripProperties& a, const StripProperties& b) {
  return a.length == b.length && a.width == b.width && a.thickness == b.thickness &&
         a.youngs_modulus == b.youngs_modulus;
}
bool strips_shared(const Model& m) {
  return same_strip(m.strips[0], m.strips[1]) && same_strip(m.strips[0], m.strips[2]);
}

// `shared_links`: name the strips "links.length" (one object in the file)
// rather than "links[i].length", so the message points at what the user wrote.
void validate_model(const Model& m, bool shared_links) {
  for (int i = 0; i < (shared_links ? 1 : kNumLimbs); ++i) {
    const std::string p = shared_links ? std::string("links") : index_path("links", i);
    check_positive(m.strips[i].length, p + ".length");
    check_positive(m.strips[i].width, p + ".width");
    check_positive(m.strips[i].thickness, p + ".thickness");
    check_positive(m.strips[i].youngs_modulus, p + ".youngs_modulus");
    // Each value can be finite while E w t^3 / 12 overflows or underflows
    // (t = 1e308, t = 1e-200): the joint stiffnesses, up to EI / (L / 5000)
    // at the finest discretisation, must be finite and positive too.
    const StripProperties& s = m.strips[i];
    const double finest_segment = s.length / 5000;
    if (!(std::isfinite(s.bending_stiffness() / finest_segment) && s.bending_stiffness() > 0))
      fail(p + ": the bending stiffness E w t^3 / 12 per segment length must be finite and > 0 (got EI = " +
           fmt(s.bending_stiffness()) + " N m^2, L = " + fmt(s.length) + " m)");
    if (!(std::isfinite(s.axial_stiffness() / finest_segment) && s.axial_stiffness() > 0))
      fail(p + ": the axial stiffness E w t per segment length must be finite and > 0 (got EA = " +
           fmt(s.axial_stiffness()) + " N, L = " + fmt(s.length) + " m)");
  }
  for (int i = 0; i < kNumLimbs; ++i) {
    const std::string p = index_path("rails", i);
    check_finite(m.rails[i].origin, p + ".origin");
    const Eigen::Vector2d& d = m.rails[i].direction;
    check_finite(d, p + ".direction");
    if (d.x() == 0.0 && d.y() == 0.0) fail(p + ".direction must be non-zero (got " + fmt(d) + ")");
    // The kinematics use b = r + q d, so q is a distance only for a unit d.
    if (std::abs(d.norm() - 1.0) > 1e-9)
      fail(p + ".direction must have unit length (got " + fmt(d) + ", length " + fmt(d.norm()) + ")");
  }
  for (int i = 0; i < kNumLimbs; ++i) {
    check_finite(m.attachments[i], index_path("platform.attachments", i));
    check_finite(m.clamp_angles[i], index_path("platform.clamp_angles", i));
  }
  check_range(m.prismatic_limits, "limits.prismatic");
  check_range(m.revolute_limits, "limits.revolute");
  check_positive(m.drive.wheel_radius, "drive.wheel_radius");
  check_positive(m.drive.passive_radius, "drive.passive_radius");
  const int n = m.discretization.segments;
  if (n < 1 || n > 5000) fail(std::string(kSegmentsRule) + " (got " + std::to_string(n) + ")");
}

using ojson = nlohmann::ordered_json;  // written in the documented key order (docs/model.md §13)
ojson to_json(const Eigen::Vector2d& v) { return ojson::array({v.x(), v.y()}); }
ojson to_json(const Range& r) { return ojson::array({r.min, r.max}); }
ojson to_json(const StripProperties& s) {
  return {{"length", s.length}, {"width", s.width}, {"thickness", s.thickness}, {"youngs_modulus", s.youngs_modulus}};
}

// Drops nlohmann's "[json.exception.parse_error.101] " prefix: users need the
// position and the cause, not the library's error code.
std::string without_prefix(const char* what) {
  const char* close = std::strstr(what, "] ");
  return (what[0] == '[' && close) ? std::string(close + 2) : std::string(what);
}

}  // namespace

Model model_from_json(const json& j) {
  check_object(j, "", {"links", "rails", "platform", "limits", "drive", "discretization"});
  Model m;

  const json& links = member(j, "", "links");
  const bool shared_links = links.is_object();
  if (shared_links) {
    m.strips.fill(read_strip(links, "links"));
  } else {
    fixed_array(links, "links", kNumLimbs, "one object for all strips or a list of 3 objects");
    for (int i = 0; i < kNumLimbs; ++i) m.strips[i] = read_strip(links[i], index_path("links", i));
  }

  const json& rails = fixed_array(member(j, "", "rails"), "rails", kNumLimbs, "a list of 3 {origin, direction}");
  for (int i = 0; i < kNumLimbs; ++i) {
    const std::string p = index_path("rails", i);
    check_object(rails[i], p, {"origin", "direction"});
    m.rails[i].origin = point(member(rails[i], p, "origin"), p + ".origin");
    Eigen::Vector2d d = point(member(rails[i], p, "direction"), p + ".direction");
    // Normalise, but leave a direction that is already unit untouched so that
    // a written model reads back bit for bit. A zero one is refused below.
    // stableNorm: |(1e300, 0)| overflows in norm() and would become (0, 0).
    const double norm = d.stableNorm();
    if (norm > 0.0 && std::abs(norm - 1.0) > 1e-12) d /= norm;
    m.rails[i].direction = d;
  }

  const json& platform = member(j, "", "platform");
  check_object(platform, "platform", {"attachments", "clamp_angles"});
  const json& attachments =
      fixed_array(member(platform, "platform", "attachments"), "platform.attachments", kNumLimbs, "a list of 3 [x, y]");
  const json& clamps =
      fixed_array(member(platform, "platform", "clamp_angles"), "platform.clamp_angles", kNumLimbs, "a list of 3 numbers");
  for (int i = 0; i < kNumLimbs; ++i) {
    m.attachments[i] = point(attachments[i], index_path("platform.attachments", i));
    m.clamp_angles[i] = number(clamps[i], index_path("platform.clamp_angles", i));
  }

  const json& limits = member(j, "", "limits");
  check_object(limits, "limits", {"prismatic", "revolute"});
  m.prismatic_limits = range(member(limits, "limits", "prismatic"), "limits.prismatic");
  m.revolute_limits = range(member(limits, "limits", "revolute"), "limits.revolute");

  const json& drive = member(j, "", "drive");
  check_object(drive, "drive", {"wheel_radius", "passive_radius"});
  m.drive.wheel_radius = number_at(drive, "drive", "wheel_radius");
  m.drive.passive_radius = number_at(drive, "drive", "passive_radius");

  const json& disc = member(j, "", "discretization");
  check_object(disc, "discretization", {"segments", "axial_compliance"});
  const json& segments = member(disc, "discretization", "segments");
  // Checked as a double before the cast: 2.5, 1e12 or "20" must not slip through.
  const double n = segments.is_number() ? segments.get<double>() : 0.0;
  if (!segments.is_number() || !(n >= 1 && n <= 5000) || n != std::floor(n))
    fail(std::string(kSegmentsRule) + " (got " + show(segments) + ")");
  m.discretization.segments = static_cast<int>(n);
  if (auto it = disc.find("axial_compliance"); it != disc.end()) {
    if (!it->is_boolean()) fail("discretization.axial_compliance must be true or false (got " + show(*it) + ")");
    m.discretization.axial_compliance = it->get<bool>();
  }

  validate_model(m, shared_links);
  return m;
}

Model load_model_file(const std::string& path) {
  // A directory opens as a stream that reads as empty: say so, not "syntax error".
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail("cannot read model file '" + path + "': it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("cannot read model file '" + path + "': " + std::strerror(errno));
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) fail("cannot read model file '" + path + "': read error");
  json j;
  try {
    j = json::parse(text.str());
  } catch (const json::exception& e) {  // syntax errors, and out_of_range for numbers like 1e999
    fail("model file '" + path + "': invalid JSON: " + without_prefix(e.what()));
  }
  try {
    return model_from_json(j);
  } catch (const ModelError& e) {
    fail("model file '" + path + "': " + e.what());
  }
}

nlohmann::ordered_json model_to_json(const Model& m) {
  ojson j;
  if (strips_shared(m)) {
    j["links"] = to_json(m.strips[0]);
  } else {
    j["links"] = ojson::array();
    for (const auto& s : m.strips) j["links"].push_back(to_json(s));
  }
  j["rails"] = ojson::array();
  for (const auto& r : m.rails) j["rails"].push_back({{"origin", to_json(r.origin)}, {"direction", to_json(r.direction)}});
  ojson attachments = ojson::array();
  for (const auto& a : m.attachments) attachments.push_back(to_json(a));
  j["platform"] = {{"attachments", attachments},
                   {"clamp_angles", ojson::array({m.clamp_angles[0], m.clamp_angles[1], m.clamp_angles[2]})}};
  j["limits"] = {{"prismatic", to_json(m.prismatic_limits)}, {"revolute", to_json(m.revolute_limits)}};
  j["drive"] = {{"wheel_radius", m.drive.wheel_radius}, {"passive_radius", m.drive.passive_radius}};
  j["discretization"] = {{"segments", m.discretization.segments},
                         {"axial_compliance", m.discretization.axial_compliance}};
  return j;
}

void validate(const Model& m) { validate_model(m, strips_shared(m)); }

}  // namespace ppcm
