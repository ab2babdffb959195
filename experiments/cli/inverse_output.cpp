#include "inverse_output.hpp"

#include <iomanip>
#include <sstream>

#include "forward_output.hpp"
#include "ppcm/core/configuration.hpp"

namespace ppcm::cli {

using ojson = nlohmann::ordered_json;

ojson inverse_json(const Model& model, const Wrench& load, const InverseObjective& objective, const InverseResult& r) {
  ojson j;
  j["status"] = to_string(r.report.status);
  j["message"] = r.report.message;
  j["meets_request"] = r.report.converged();
  const bool point = r.has_point;
  ojson inputs = ojson::array(), motors = ojson::array();
  if (point)
    for (int k = 0; k < kNumLimbs; ++k) {
      inputs.push_back(r.inputs(2 * k));
      inputs.push_back(r.inputs(2 * k + 1));
      const auto m = motor_angles(model.drive, r.inputs(2 * k), r.inputs(2 * k + 1));
      motors.push_back({m[0], m[1]});
    }
  j["inputs"] = point ? inputs : ojson();
  j["motor_angles"] = point ? motors : ojson();
  j["objective"] = {{"name", objective.name()}, {"value", r.objective_value ? ojson(*r.objective_value) : ojson()}};
  j["inverse_solver"] = r.report.solver;
  j["inverse_iterations"] = r.report.iterations;
  j["tracking_steps"] = r.tracking_steps;
  j["inverse_time_s"] = r.report.time_s;
  if (r.global) {
    const GlobalSearchResult& g = *r.global;
    j["search"] = {{"strategy", "global"},
                   {"samples", g.sampling->samples.size()},
                   {"walk_moves", g.sampling->node_solves},
                   {"samples_stiffness_positive", g.positive_samples},
                   {"refined", g.refined},
                   {"polished", g.polished},
                   {"stationary", g.stationary},
                   {"coarse_sampling", g.coarse_sampling},
                   {"sampling_reused", g.sampling->reused},
                   {"quick_sampling", g.quick},
                   {"sampling_time_s", g.sampling->time_s},
                   {"time_s", g.time_s}};
  } else {
    j["search"] = {{"strategy", "local"}};
  }
  const bool equilibrium = r.equilibrium.report.converged();
  j["pose_error"] = equilibrium ? ojson({r.pose_error(0), r.pose_error(1), r.pose_error(2)}) : ojson();
  // The equilibrium at the inputs: every key of `forward`, except that its
  // status and message are the inverse problem's.
  ForwardResult shown = r.equilibrium;
  if (!equilibrium) shown.report.status = SolveStatus::kNumericalFailure;
  shown.inputs = r.inputs;
  shown.load = load;
  const ojson forward = forward_json(model, shown);
  for (const auto& [key, value] : forward.items())
    if (key != "status" && key != "message" && !j.contains(key)) j[key] = value;
  return j;
}

std::string inverse_text(const ojson& j) {
  std::ostringstream os;
  os << std::setprecision(6);
  os << "status      " << j["status"].get<std::string>() << ": " << j["message"].get<std::string>() << "\n";
  if (!j["inputs"].is_null()) {
    os << "inputs      ";
    for (int k = 0; k < 3; ++k)
      os << "q" << k + 1 << " = " << j["inputs"][2 * k].get<double>() << " m, psi" << k + 1 << " = "
         << j["inputs"][2 * k + 1].get<double>() << " rad" << (k < 2 ? "; " : "\n");
    os << "motors      ";
    for (int k = 0; k < 3; ++k)
      os << "limb " << k + 1 << " (" << j["motor_angles"][k][0].get<double>() << ", "
         << j["motor_angles"][k][1].get<double>() << ") rad" << (k < 2 ? "; " : "\n");
    const ojson& value = j["objective"]["value"];
    os << "objective   " << j["objective"]["name"].get<std::string>() << " = ";
    if (value.is_null())
      os << "(cannot be evaluated at these inputs)";
    else
      os << value.get<double>();
    os << (j["meets_request"].get<bool>() ? "" : "  (DOES NOT MEET THE REQUEST)") << "\n";
  }
  if (!j["pose_error"].is_null()) {
    ojson f = j;
    f["status"] = "equilibrium";
    f["message"] = "at these inputs";
    os << forward_text(f);
  }
  return os.str();
}

}  // namespace ppcm::cli
