#include "modes_path_output.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "forward_output.hpp"
#include "ppcm/core/configuration.hpp"

namespace ppcm::cli {

using ojson = nlohmann::ordered_json;

namespace {
ojson vec(const Eigen::Ref<const Eigen::VectorXd>& v) {
  ojson a = ojson::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}
ojson finite_or_null(double v) { return std::isfinite(v) ? ojson(v) : ojson(); }
std::string signs(const ojson& b) {
  std::ostringstream os;
  os << "[";
  for (size_t k = 0; k < b.size(); ++k) {
    const int s = b[k].get<int>();
    os << (k ? ", " : "") << (s > 0 ? "+1" : s < 0 ? "-1" : "0");
  }
  os << "]";
  return os.str();
}
}  // namespace

ojson modes_json(const Model& model, const ModesResult& r) {
  ojson j;
  // --time-limit: status time_limit, with what was found so far.
  j["status"] = r.time_limit_reached ? "time_limit" : to_string(r.status);
  j["message"] = r.message;
  j["inputs"] = vec(r.inputs);
  j["load"] = vec(r.load);
  j["solver"] = r.solver;
  j["starts_tried"] = r.starts_tried;
  j["deflated_solves"] = r.deflated_solves;
  j["deflation_used"] = r.deflation_used;
  j["time_s"] = r.time_s;
  ojson modes = ojson::array();
  for (size_t k = 0; k < r.modes.size(); ++k) {
    ojson m = forward_json(model, r.modes[k]);
    m["found_by"] = r.found_by[k];
    modes.push_back(m);
  }
  j["modes"] = modes;
  return j;
}

std::string modes_text(const ojson& j) {
  std::ostringstream os;
  os << "status      " << j["status"].get<std::string>() << ": " << j["message"].get<std::string>() << "\n";
  os << std::setprecision(6);
  int k = 1;
  for (const auto& m : j["modes"]) {
    const auto& p = m["pose"];
    os << "mode " << k++ << "      " << (m["stable"].get<bool>() ? "stable  " : "UNSTABLE") << "  pose (" << p[0].get<double>()
       << " m, " << p[1].get<double>() << " m, " << p[2].get<double>() << " rad), energy " << m["energy"].get<double>()
       << " J, margin " << (m["stability_margin"].is_null() ? std::string("-") : std::to_string(m["stability_margin"].get<double>()))
       << ", order " << m["limb_order"].get<std::string>() << ", bending " << signs(m["bending"]) << "\n";
  }
  return os.str();
}

ojson path_json(const Model& model, const PathResult& r) {
  ojson j;
  j["status"] = r.time_limit_reached ? "time_limit" : to_string(r.report.status);
  j["message"] = r.report.message;
  ojson points = ojson::array();
  for (const PathPoint& p : r.points) {
    ojson bending = ojson::array();
    for (int b : p.bending) bending.push_back(b);
    points.push_back({{"t", p.t},
                      {"inputs", vec(p.inputs)},
                      {"load", vec(p.load)},
                      {"pose", vec(p.pose)},
                      {"stable", p.stable},
                      {"stability_margin", finite_or_null(p.stability_margin)},
                      {"bending", bending},
                      {"limb_order", p.limb_order},
                      {"energy", p.energy},
                      {"branch", p.branch}});
  }
  j["points"] = points;
  ojson events = ojson::array();
  for (const PathEvent& e : r.events) {
    ojson ev = {{"type", to_string(e.type)},
                {"t", e.t},
                {"inputs", vec(e.inputs)},
                {"load", vec(e.load)},
                {"pose", vec(e.pose)},
                {"stability_margin", finite_or_null(e.stability_margin)},
                {"message", e.message}};
    if (e.type == PathEventType::kSnap) {
      ev["from_pose"] = vec(e.from_pose);
      ev["energy_change"] = e.energy_change;
    }
    events.push_back(ev);
  }
  j["events"] = events;
  j["iterations"] = r.report.iterations;
  j["time_s"] = r.report.time_s;
  j["end"] = forward_json(model, r.end);
  return j;
}

std::string path_text(const ojson& j) {
  std::ostringstream os;
  os << std::setprecision(6);
  os << "status      " << j["status"].get<std::string>() << ": " << j["message"].get<std::string>() << "\n";
  os << "points      " << j["points"].size() << "\n";
  for (const auto& e : j["events"]) {
    const auto& p = e["pose"];
    os << "event       " << std::left << std::setw(13) << e["type"].get<std::string>() << std::right << " t = "
       << e["t"].get<double>() << ", load (" << e["load"][0].get<double>() << ", " << e["load"][1].get<double>() << ", "
       << e["load"][2].get<double>() << "), pose (" << p[0].get<double>() << ", " << p[1].get<double>() << ", "
       << p[2].get<double>() << ")\n";
  }
  if (!j["end"]["pose"].is_null()) {
    ojson end = j["end"];
    end["status"] = "end";
    end["message"] = "the equilibrium at t = 1";
    os << forward_text(end);
  }
  return os.str();
}

}  // namespace ppcm::cli
