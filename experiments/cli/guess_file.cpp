#include "guess_file.hpp"

#include <fstream>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "arguments.hpp"
#include "ppcm/core/limb_chain.hpp"
#include "ppcm/core/se2.hpp"
#include "ppcm/problems/forward_equilibrium.hpp"

namespace ppcm::cli {

namespace {

bool is_equilibrium(const nlohmann::json& j) {
  return j.is_object() && j.contains("pose") && j["pose"].is_array() && j.contains("limbs") && j["limbs"].is_array() &&
         j.contains("tip_wrenches") && j["tip_wrenches"].is_array();
}

}  // namespace

Eigen::VectorXd read_guess_state(const std::string& path, const Model& model) {
  const std::string where = "--guess " + path;
  nlohmann::json doc;
  try {
    if (path == "-") {
      doc = nlohmann::json::parse(std::cin);
    } else {
      std::ifstream in(path);
      if (!in) throw UsageError(where + ": cannot be read");
      doc = nlohmann::json::parse(in);
    }
  } catch (const nlohmann::json::exception& e) {
    throw UsageError(where + ": not JSON (" + std::string(e.what()) + ")");
  }
  const nlohmann::json* eq = nullptr;
  if (is_equilibrium(doc)) eq = &doc;
  else if (doc.contains("end") && is_equilibrium(doc["end"])) eq = &doc["end"];
  else if (doc.contains("modes") && doc["modes"].is_array() && !doc["modes"].empty() && is_equilibrium(doc["modes"][0]))
    eq = &doc["modes"][0];
  if (!eq) throw UsageError(where + ": holds no equilibrium (pose, tip_wrenches and limbs of forward, modes or path)");
  try {
    const Discretization& d = model.discretization;
    const ForwardLayout L{model.passive_joints_per_limb()};
    Eigen::VectorXd x = Eigen::VectorXd::Zero(L.size());
    const auto& limbs = (*eq)["limbs"];
    const auto& wrenches = (*eq)["tip_wrenches"];
    if (limbs.size() != kNumLimbs || wrenches.size() != kNumLimbs) throw UsageError(where + ": needs 3 limbs");
    for (int j = 0; j < kNumLimbs; ++j) {
      const auto& angles = limbs[j].at("joint_angles");
      if (static_cast<int>(angles.size()) != d.segments) {
        std::ostringstream os;
        os << where << ": limb " << j + 1 << " has " << angles.size() << " joint angles, the model " << d.segments
           << " segments (use the same --segments and model)";
        throw UsageError(os.str());
      }
      const bool axial = limbs[j].contains("axial_extensions");
      if (axial != d.axial_compliance)
        throw UsageError(where + (axial ? ": has axial extensions, the model none (--axial-compliance?)"
                                        : ": has no axial extensions, the model has axial compliance"));
      for (int i = 0; i < d.segments; ++i) {
        x(L.theta(j) + passive_revolute_index(d, i)) = angles.at(i).get<double>();
        if (axial) x(L.theta(j) + passive_revolute_index(d, i) + 1) = limbs[j]["axial_extensions"].at(i).get<double>();
      }
      // The file's wrench is about the tip point; the state's is spatial.
      const auto& points = limbs[j].at("points");
      if (!points.is_array() || points.empty())
        throw UsageError(where + ": limb " + std::to_string(j + 1) + " has no points (its tip is the last one)");
      const auto& tip = points.back();
      const se2::Vec2 p(tip.at(0).get<double>(), tip.at(1).get<double>());
      const se2::Vec2 f(wrenches[j].at(0).get<double>(), wrenches[j].at(1).get<double>());
      // Read before the comma initialiser: a throw inside one leaves it
      // unfinished, and its destructor asserts.
      const double m = wrenches[j].at(2).get<double>();
      x.segment<3>(L.wrench(j)) << f, m + se2::cross(p, f);
    }
    for (int k = 0; k < 3; ++k) x(L.pose() + k) = (*eq)["pose"].at(k).get<double>();
    if (!x.allFinite()) throw UsageError(where + ": the state is not finite");
    return x;
  } catch (const nlohmann::json::exception& e) {
    throw UsageError(where + ": malformed equilibrium (" + std::string(e.what()) + ")");
  }
}

}  // namespace ppcm::cli
