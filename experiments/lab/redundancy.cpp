// `ppcm experiment redundancy`: three stable input sets for one pose, the
// paper's Fig. 2 a-c (stiff both ways, soft both ways, stiff along y and soft
// along x), picked from the sampled redundancy (redundancy_sets.cpp says how
// and why) and each round-tripped by a forward solve.
#include <algorithm>
#include <cstdio>
#include <sstream>

#include "experiments.hpp"
#include "ppcm/core/configuration.hpp"
#include "redundancy_sets.hpp"

namespace ppcm::experiments {

namespace {

std::string format(const char* fmt, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, a, b, c, d);
  return buf;
}

std::string bending_text(const std::array<int, kNumLimbs>& b) {
  std::string s;
  for (int j = 0; j < kNumLimbs; ++j) s += (j ? "," : "") + std::string(b[j] > 0 ? "+1" : b[j] < 0 ? "-1" : "0");
  return s;
}

CsvTable sets_table(const RedundancySets& r) {
  std::vector<CsvColumn> cols = {
      {"set_index", "1", "1: stiff both ways, 2: soft both ways, 3: stiff along y and soft along x (paper's order)"},
      {"set", "", "the set's name"},
      {"q1_m", "m", "prismatic input of limb 1"},
      {"psi1_rad", "rad", "revolute input of limb 1 (0: strip straight up, > 0 tilts towards -x)"},
      {"q2_m", "m", "prismatic input of limb 2"},
      {"psi2_rad", "rad", "revolute input of limb 2"},
      {"q3_m", "m", "prismatic input of limb 3"},
      {"psi3_rad", "rad", "revolute input of limb 3"},
      {"x_m", "m", "platform x reached by the forward round trip"},
      {"y_m", "m", "platform y reached"},
      {"phi_rad", "rad", "platform angle reached"},
      {"pose_error_inf", "m", "max |reached - asked| over x, y [m] and phi [rad]"},
      {"K_xx_N_per_m", "N/m", "Cartesian stiffness dfx/dx at zero load"},
      {"K_xy_N_per_m", "N/m", "dfx/dy (= dfy/dx)"},
      {"K_xphi_N_per_rad", "N/rad", "dfx/dphi (= dmz/dx [N m/m])"},
      {"K_yy_N_per_m", "N/m", "dfy/dy"},
      {"K_yphi_N_per_rad", "N/rad", "dfy/dphi (= dmz/dy)"},
      {"K_phiphi_Nm_per_rad", "N m/rad", "dmz/dphi"},
      {"C_xx_m_per_N", "m/N", "compliance dx/dfx: displacement along x per newton along x"},
      {"C_yy_m_per_N", "m/N", "compliance dy/dfy"},
      {"stiffness_x_N_per_m", "N/m", "1 / C_xx: stiffness along x with y and phi free"},
      {"stiffness_y_N_per_m", "N/m", "1 / C_yy: stiffness along y with x and phi free"},
      {"stability_margin_Nm_per_rad", "N m/rad",
       "smallest eigenvalue of the reduced Hessians (docs/model.md, stability): > 0 stable"},
      {"stable", "1", "1 if stable by the analysis"},
      {"limb_order", "", "limbs by increasing q along the rail"},
      {"bending1", "1", "strip 1 bows left (+1) or right (-1) of its chord"},
      {"bending2", "1", "strip 2"},
      {"bending3", "1", "strip 3"},
      {"energy_J", "J", "elastic energy of the strips"},
      {"target_percentile_x", "1", "percentile of K_x over the stable samples the set was picked at [%]"},
      {"target_percentile_y", "1", "percentile of K_y the set was picked at [%]"},
  };
  CsvTable t("redundancy_sets", cols);
  for (const RedundancySet& s : r.sets) {
    const ForwardResult& e = s.equilibrium;
    const Eigen::Matrix3d& K = *e.analysis.stiffness;
    const Eigen::Matrix3d& C = e.analysis.compliance;
    const Pose& p = e.shape->pose;
    t.add({(long long)s.index, s.name, s.inputs(0), s.inputs(1), s.inputs(2), s.inputs(3), s.inputs(4), s.inputs(5),
           p(0), p(1), p(2), s.pose_error.lpNorm<Eigen::Infinity>(), K(0, 0), K(0, 1), K(0, 2), K(1, 1), K(1, 2),
           K(2, 2), C(0, 0), C(1, 1), s.stiffness_x, s.stiffness_y, e.analysis.stability_margin,
           (long long)e.analysis.stable, limb_order(s.inputs), (long long)e.shape->bending[0],
           (long long)e.shape->bending[1], (long long)e.shape->bending[2], e.shape->energy, s.target_percentile_x,
           s.target_percentile_y});
  }
  return t;
}

CsvTable shapes_table(const RedundancySets& r) {
  CsvTable t("redundancy_shapes", {{"set_index", "1", "the set (1, 2, 3)"},
                                   {"set", "", "the set's name"},
                                   {"strip", "1", "the limb (1, 2, 3)"},
                                   {"point", "1", "0: the base on the rail, then the joints, last: the clamp on the platform"},
                                   {"x_m", "m", "point x"},
                                   {"y_m", "m", "point y"}});
  for (const RedundancySet& s : r.sets)
    for (int j = 0; j < kNumLimbs; ++j) {
      const auto& pts = s.equilibrium.shape->points[j];
      for (std::size_t i = 0; i < pts.size(); ++i)
        t.add({(long long)s.index, s.name, (long long)(j + 1), (long long)i, pts[i](0), pts[i](1)});
    }
  return t;
}

}  // namespace

ExperimentOutcome run_redundancy(const ExperimentConfig& config) {
  ExperimentOutcome o;
  const RedundancySets r = compute_redundancy_sets(config.model, config.progress);
  if (!r.ok) {
    o.ran = false;
    o.message = r.message;
    return o;
  }
  o.ran = true;
  o.tables.push_back(sets_table(r));
  o.tables.push_back(shapes_table(r));
  o.figures = {"redundancy.png"};

  auto& s = o.summary;
  s["pose"] = {r.pose(0), r.pose(1), r.pose(2)};
  s["samples"] = r.samples;
  s["stable_samples"] = r.stable_samples;
  s["sampling_time_s"] = r.sampling_time_s;
  s["stiffness_x_range_N_per_m"] = {r.stiffness_x_min, r.stiffness_x_max};
  s["stiffness_y_range_N_per_m"] = {r.stiffness_y_min, r.stiffness_y_max};
  nlohmann::ordered_json sets = nlohmann::ordered_json::array();
  double worst_error = 0, least_margin = 1e300;
  bool all_stable = true;
  for (const RedundancySet& e : r.sets) {
    const ForwardResult& f = e.equilibrium;
    worst_error = std::max(worst_error, e.pose_error.lpNorm<Eigen::Infinity>());
    least_margin = std::min(least_margin, f.analysis.stability_margin);
    all_stable = all_stable && f.analysis.stable;
    sets.push_back({{"index", e.index},
                    {"name", e.name},
                    {"inputs", std::vector<double>(e.inputs.data(), e.inputs.data() + 6)},
                    {"stiffness_x_N_per_m", e.stiffness_x},
                    {"stiffness_y_N_per_m", e.stiffness_y},
                    {"stability_margin", f.analysis.stability_margin},
                    {"pose_error_inf", e.pose_error.lpNorm<Eigen::Infinity>()},
                    {"limb_order", limb_order(e.inputs)},
                    {"bending", bending_text(f.shape->bending)}});
  }
  s["sets"] = sets;

  const RedundancySet &s1 = r.sets[0], &s2 = r.sets[1], &s3 = r.sets[2];
  o.claims.push_back({"the three sets hold the same pose: each forward round trip reaches it to 1e-8",
                      worst_error <= 1e-8, format("largest |pose error| %.2g (m, rad)", worst_error)});
  o.claims.push_back({"each set is stable", all_stable, format("least stability margin %.4g N m/rad", least_margin)});
  o.claims.push_back({"set 1 is the stiffest along x and set 2 is softer than sets 1 and 3 along y (analysis at zero load)",
                      s1.stiffness_x > s2.stiffness_x && s1.stiffness_x > s3.stiffness_x &&
                          s2.stiffness_y < s1.stiffness_y && s2.stiffness_y < s3.stiffness_y,
                      format("K_x = %.4g, %.4g, %.4g N/m; ", s1.stiffness_x, s2.stiffness_x, s3.stiffness_x) +
                          format("K_y = %.4g, %.4g, %.4g N/m (sets 1, 2, 3)", s1.stiffness_y, s2.stiffness_y,
                                 s3.stiffness_y)});
  o.claims.push_back({"the redundancy changes the stiffness at one pose by more than a factor 5 along x and along y",
                      s1.stiffness_x > 5 * s2.stiffness_x && s1.stiffness_y > 5 * s2.stiffness_y,
                      format("K_x(1)/K_x(2) = %.3g, K_y(1)/K_y(2) = %.3g", s1.stiffness_x / s2.stiffness_x,
                             s1.stiffness_y / s2.stiffness_y)});

  o.table_lines.push_back(format("pose (%.3g m, %.3g m, %.3g rad), zero load; ", r.pose(0), r.pose(1), r.pose(2)) +
                          std::to_string(r.stable_samples) + " stable of " + std::to_string(r.samples) +
                          " sampled equilibria");
  o.table_lines.push_back("set  name             q1 [m]  psi1    q2 [m]  psi2    q3 [m]  psi3     K_x [N/m]  K_y [N/m]"
                          "  margin    order  bending");
  for (const RedundancySet& e : r.sets) {
    char buf[320];
    std::snprintf(buf, sizeof buf, "%-4d %-15s %7.4f %7.4f %7.4f %7.4f %7.4f %7.4f %10.4g %10.4g %9.3g  %-6s %s",
                  e.index, e.name.c_str(), e.inputs(0), e.inputs(1), e.inputs(2), e.inputs(3), e.inputs(4),
                  e.inputs(5), e.stiffness_x, e.stiffness_y, e.equilibrium.analysis.stability_margin,
                  limb_order(e.inputs).c_str(), bending_text(e.equilibrium.shape->bending).c_str());
    o.table_lines.push_back(buf);
  }
  return o;
}

}  // namespace ppcm::experiments
