#include "forward_output.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "ppcm/core/configuration.hpp"

namespace ppcm::cli {

using ojson = nlohmann::ordered_json;

namespace {
ojson rows(const Eigen::Matrix3d& m) {
  ojson a = ojson::array();
  for (int i = 0; i < 3; ++i) a.push_back({m(i, 0), m(i, 1), m(i, 2)});
  return a;
}
ojson vec(const Eigen::Ref<const Eigen::VectorXd>& v) {
  ojson a = ojson::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}
}  // namespace

ojson forward_json(const Model& model, const ForwardResult& r) {
  // An unstable equilibrium is still an equilibrium: report it, flagged.
  const bool has_state = r.has_equilibrium();
  const Discretization& d = model.discretization;
  const ForwardLayout L{model.passive_joints_per_limb()};
  ojson j;
  j["status"] = to_string(r.report.status);
  j["message"] = r.report.message;
  j["pose"] = has_state ? vec(r.shape->pose) : ojson();
  ojson wrenches = ojson::array(), limbs = ojson::array(), bending = ojson::array();
  if (has_state) {
    for (int k = 0; k < kNumLimbs; ++k) {
      wrenches.push_back(vec(r.shape->tip_wrenches[k]));
      ojson angles = ojson::array(), points = ojson::array();
      for (int i = 0; i < d.segments; ++i) angles.push_back(r.state(L.theta(k) + passive_revolute_index(d, i)));
      for (const auto& p : r.shape->points[k]) points.push_back({p.x(), p.y()});
      ojson limb = {{"joint_angles", angles}};
      if (d.axial_compliance) {
        ojson stretch = ojson::array();
        for (int i = 0; i < d.segments; ++i) stretch.push_back(r.state(L.theta(k) + passive_revolute_index(d, i) + 1));
        limb["axial_extensions"] = stretch;
      }
      limb["points"] = points;
      limbs.push_back(limb);
      bending.push_back(r.shape->bending[k]);
    }
  }
  j["tip_wrenches"] = has_state ? wrenches : ojson();
  j["compliance"] = has_state && r.analysis.has_compliance ? rows(r.analysis.compliance) : ojson();
  j["stiffness"] = has_state && r.analysis.stiffness ? rows(*r.analysis.stiffness) : ojson();
  j["stable"] = has_state ? ojson(r.analysis.stable) : ojson();
  j["stability_margin"] =
      has_state && std::isfinite(r.analysis.stability_margin) ? ojson(r.analysis.stability_margin) : ojson();
  j["unique"] = has_state ? ojson(r.analysis.wrenches_unique) : ojson();
  j["energy"] = has_state ? ojson(r.shape->energy) : ojson();
  j["limb_order"] = limb_order(r.inputs);
  j["bending"] = has_state ? bending : ojson();
  j["solver"] = r.report.solver;
  j["segments"] = d.segments;
  j["axial_compliance"] = d.axial_compliance;
  j["iterations"] = r.report.iterations;
  j["continuation_steps"] = r.continuation_steps;
  j["residual_inf"] = r.report.residual_inf;
  j["solve_time_s"] = r.report.time_s;
  j["inputs"] = vec(r.inputs);
  j["load"] = vec(r.load);
  j["limbs"] = has_state ? limbs : ojson();
  return j;
}

namespace {
std::string num(const ojson& v, int prec = 6) {
  if (v.is_null()) return "-";
  std::ostringstream os;
  os << std::setprecision(prec) << v.get<double>();
  return os.str();
}
std::string matrix_text(const ojson& m, const char* indent) {
  std::ostringstream os;
  for (const auto& row : m) {
    os << indent;
    for (const auto& v : row) os << std::setw(14) << num(v, 6);
    os << "\n";
  }
  return os.str();
}
}  // namespace

std::string forward_text(const ojson& j) {
  std::ostringstream os;
  os << "status      " << j["status"].get<std::string>() << ": " << j["message"].get<std::string>() << "\n";
  if (!j["pose"].is_null()) {
    const auto& p = j["pose"];
    os << "pose        x = " << num(p[0]) << " m, y = " << num(p[1]) << " m, phi = " << num(p[2]) << " rad\n";
    os << "mode        limb order " << j["limb_order"].get<std::string>() << ", bending [";
    for (size_t k = 0; k < j["bending"].size(); ++k) {
      const int b = j["bending"][k].get<int>();
      os << (k ? ", " : "") << (b > 0 ? "+1" : b < 0 ? "-1" : "0");
    }
    os << "]\n";
    os << "stability   " << (j["stable"].get<bool>() ? "stable" : "UNSTABLE") << ", margin " << num(j["stability_margin"])
       << (j["unique"].get<bool>() ? "" : " (tip wrenches not unique: a self-stress is possible)") << "\n";
    os << "stiffness   K = d(fx, fy, mz)/d(x, y, phi) [N/m, N/rad; N m/m, N m/rad]\n";
    if (j["stiffness"].is_null()) os << "            undefined: C is singular (a direction the strips hold rigidly)\n";
    else os << matrix_text(j["stiffness"], "          ");
    os << "compliance  C = K^-1\n";
    if (j["compliance"].is_null())
      os << "            undefined: K is singular, or a strip with its tip held is neutrally stable\n";
    else os << matrix_text(j["compliance"], "          ");
    os << "tip wrench  (fx N, fy N, mz N m about the tip) on each strip\n";
    for (size_t k = 0; k < j["tip_wrenches"].size(); ++k) {
      const auto& w = j["tip_wrenches"][k];
      os << "  limb " << k + 1 << "    " << std::setw(14) << num(w[0]) << std::setw(14) << num(w[1]) << std::setw(14) << num(w[2]) << "\n";
    }
  }
  os << "solver      " << j["solver"].get<std::string>() << ", " << j["segments"].get<int>() << " segments, "
     << j["iterations"].get<int>() << " iterations, " << j["continuation_steps"].get<int>() << " continuation steps, |r|_inf = "
     << num(j["residual_inf"], 3) << ", " << num(j["solve_time_s"], 3) << " s\n";
  return os.str();
}

}  // namespace ppcm::cli
