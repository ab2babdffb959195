#include "stiffness_range_output.hpp"

#include <iomanip>
#include <sstream>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/equilibrium_shape.hpp"

namespace ppcm::cli {

using ojson = nlohmann::ordered_json;

namespace {
ojson vec(const Eigen::VectorXd& v) {
  ojson a = ojson::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}
ojson rows(const Eigen::Matrix3d& m) {
  ojson a = ojson::array();
  for (int i = 0; i < 3; ++i) a.push_back({m(i, 0), m(i, 1), m(i, 2)});
  return a;
}
}  // namespace

ojson stiffness_range_json(const Model& model, const Pose& pose, const Wrench& load, const StiffnessRangeResult& r,
                           bool with_samples) {
  ojson j;
  j["status"] = to_string(r.report.status);
  j["message"] = r.report.message;
  j["pose"] = vec(pose);
  j["load"] = vec(load);
  ojson dirs = ojson::array();
  for (const DirectionRange& d : r.directions) {
    ojson e;
    e["direction"] = vec(d.direction);
    e["min"] = d.found ? ojson(d.least.stiffness) : ojson();
    e["max"] = d.found ? ojson(d.greatest.stiffness) : ojson();
    e["min_inputs"] = d.found ? vec(d.least.inputs) : ojson();
    e["max_inputs"] = d.found ? vec(d.greatest.inputs) : ojson();
    dirs.push_back(e);
  }
  j["directions"] = dirs;
  j["samples_count"] = r.sampling ? r.sampling->samples.size() : 0;
  j["time_s"] = r.report.time_s;
  if (with_samples && r.sampling) {
    // Every sample that is stable by the analysis (the stiffness and the
    // stability from the same dense analysis the forward solve reports).
    const InverseEquilibrium problem(make_manipulator(model), pose, load);
    ojson samples = ojson::array();
    for (const RedundancySample& s : r.sampling->samples) {
      if (!s.stiffness) continue;
      const EquilibriumAnalysis a = analyze_inverse_point(problem, s.y);
      if (!a.stable || !a.stiffness) continue;
      const Inputs u = s.y.head<6>();
      const ForwardEquilibrium forward = problem.forward_at(u);
      const EquilibriumShape shape = describe_equilibrium(forward, problem.forward_state_of(s.y));
      samples.push_back({{"inputs", vec(u)},
                         {"limb_order", limb_order(u)},
                         {"bending", {shape.bending[0], shape.bending[1], shape.bending[2]}},
                         {"stiffness", rows(*a.stiffness)}});
    }
    j["samples"] = samples;
  }
  return j;
}

std::string stiffness_range_text(const ojson& j) {
  std::ostringstream os;
  os << std::setprecision(6);
  os << "status      " << j["status"].get<std::string>() << ": " << j["message"].get<std::string>() << "\n";
  for (const auto& d : j["directions"]) {
    os << "direction   (" << d["direction"][0].get<double>() << ", " << d["direction"][1].get<double>() << ", "
       << d["direction"][2].get<double>() << "): ";
    if (d["min"].is_null()) {
      os << "no stable equilibrium\n";
      continue;
    }
    os << "stiffness " << d["min"].get<double>() << " .. " << d["max"].get<double>() << "\n";
  }
  return os.str();
}

}  // namespace ppcm::cli
