// variable-stiffness: the attainable Cartesian stiffness at one pose,
// (0, 0.2, 0) with no load (the pose of the old experiments/
// stiffness_region.py), over the stable actuations within the limits.
//
// - The samples: every equilibrium of the sampled redundancy at the pose
//   (redundancy_sampling.hpp, all working modes and limb orders) that the
//   dense analysis finds stable, with its stiffness K = C^-1 and the
//   stiffness along x and y, 1 / C_xx and 1 / C_yy (the force per unit
//   displacement with the other directions free; K_xx, K_yy hold the others
//   and are at least as large).
// - The extremes: stiffness_range's least and greatest along x and y, each
//   solved forward at its inputs (the round trip) and reported from there.
// - The max-stiffness inverse along x (solve_inverse, global search), which
//   the range's greatest along x must reach.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>

#include "experiments.hpp"
#include "parallel.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/equilibrium_shape.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"
#include "ppcm/problems/inverse_objectives.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/stiffness_range.hpp"

namespace ppcm::experiments {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Point {
  std::string kind;  // sample, least_x, greatest_x, least_y, greatest_y, max_stiffness_inverse_x
  Inputs inputs = Inputs::Zero();
  std::string limb_order, bending;
  Eigen::Matrix3d K = Eigen::Matrix3d::Constant(kNaN), C = Eigen::Matrix3d::Constant(kNaN);
  double margin = kNaN;
  double pose_error = kNaN;  // round trip: |achieved - asked|_inf (extremes and the inverse)
  bool stable = false;
};

std::string signs(const std::array<int, 3>& b) {
  std::string s;
  for (int v : b) s += v > 0 ? '+' : v < 0 ? '-' : '0';
  return s;
}

std::string fmt(double v, int digits = 4) {
  std::ostringstream os;
  os << std::setprecision(digits) << v;
  return os.str();
}

// A point from a forward result (the round trip of an extreme).
Point from_forward(const std::string& kind, const ForwardResult& r, const Pose& pose, const ForwardLayout& FL) {
  Point p;
  p.kind = kind;
  p.inputs = r.inputs;
  p.limb_order = limb_order(r.inputs);
  if (r.shape) p.bending = signs(r.shape->bending);
  if (r.has_equilibrium()) {
    if (r.analysis.has_compliance) p.C = r.analysis.compliance;  // else NaN: an empty field, not 1/0
    if (r.analysis.stiffness) p.K = *r.analysis.stiffness;
    p.margin = r.analysis.stability_margin;
    p.stable = r.analysis.stable;
    p.pose_error = (r.state.segment<3>(FL.pose()) - pose).lpNorm<Eigen::Infinity>();
  }
  return p;
}

}  // namespace

ExperimentOutcome run_variable_stiffness(const ExperimentConfig& config) {
  ExperimentOutcome out;
  const Model& model = config.model;
  const Pose pose(0.0, 0.2, 0.0);
  const Wrench load = Wrench::Zero();
  const ForwardLayout FL{model.passive_joints_per_limb()};

  // The default sampling in quick mode too: at n = 10 a thinner one (step
  // 0.8, 64 seeds) left the greatest along y without a round trip.
  StiffnessRangeOptions range_options;
  config.progress->start("variable-stiffness: stiffness range along x and y", 0);
  const StiffnessRangeResult range =
      stiffness_range(model, pose, load, {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()}, range_options);
  config.progress->finish();
  if (!range.report.converged() || !range.sampling) {
    out.ran = false;
    out.message = std::string("stiffness_range at (0, 0.2, 0) did not answer: ") + to_string(range.report.status) +
                  ": " + range.report.message;
    return out;
  }

  // Every stable sample, by the dense analysis (as `stiffness-range --samples`).
  const auto manipulator = make_manipulator(model);
  const std::vector<RedundancySample>& all = range.sampling->samples;
  std::vector<Point> samples(all.size());
  config.progress->start("variable-stiffness: analysing the samples", long(all.size()));
  parallel_for(config.jobs, long(all.size()), [&](long i) {
    const RedundancySample& s = all[i];
    config.progress->tick();
    if (!s.stiffness) return;  // C not positive definite: not stable
    const InverseEquilibrium problem(manipulator, pose, load);
    const EquilibriumAnalysis a = analyze_inverse_point(problem, s.y);
    if (!a.stable || !a.stiffness) return;
    Point& p = samples[i];
    p.kind = "sample";
    p.inputs = s.y.head<6>();
    p.limb_order = limb_order(p.inputs);
    const ForwardEquilibrium forward = problem.forward_at(p.inputs);
    p.bending = signs(describe_equilibrium(forward, problem.forward_state_of(s.y)).bending);
    p.K = *a.stiffness;
    p.C = a.compliance;  // defined: a stiffness implies a compliance
    p.margin = a.stability_margin;
    p.stable = true;
  });
  config.progress->finish();
  samples.erase(std::remove_if(samples.begin(), samples.end(), [](const Point& p) { return p.kind.empty(); }),
                samples.end());

  // The extremes (round-tripped by stiffness_range).
  std::vector<Point> extremes;
  const char* axis[2] = {"x", "y"};
  for (int d = 0; d < 2; ++d) {
    extremes.push_back(from_forward(std::string("least_") + axis[d], range.directions[d].least.equilibrium, pose, FL));
    extremes.push_back(
        from_forward(std::string("greatest_") + axis[d], range.directions[d].greatest.equilibrium, pose, FL));
  }

  // The max-stiffness inverse along x, on the same sampling options.
  config.progress->start("variable-stiffness: max-stiffness inverse along x", 0);
  const auto objective = make_max_stiffness_objective(Eigen::Vector3d::UnitX(), characteristic_length(model));
  InverseSolveOptions inverse_options;
  inverse_options.global.sampling = range_options.search.sampling;
  const InverseResult inverse = solve_inverse(model, pose, load, *objective, inverse_options);
  config.progress->finish();
  if (!inverse.report.converged()) {
    out.ran = false;
    out.message = std::string("the max-stiffness inverse along x at (0, 0.2, 0) failed: ") +
                  to_string(inverse.report.status) + ": " + inverse.report.message;
    return out;
  }
  if (!inverse.equilibrium.analysis.has_compliance) {  // its objective needs C: checked, not assumed
    out.ran = false;
    out.message = "the max-stiffness inverse along x at (0, 0.2, 0) ended where the compliance is not defined";
    return out;
  }
  const Point inverse_point = from_forward("max_stiffness_inverse_x", inverse.equilibrium, pose, FL);

  CsvTable t("variable_stiffness",
             {{"kind", "", "sample (a stable sampled equilibrium), least_x/greatest_x/least_y/greatest_y "
                           "(stiffness_range's extremes, round-tripped) or max_stiffness_inverse_x"},
              {"limb_order", "", "limbs by increasing q, e.g. 1-2-3"},
              {"bending", "", "bending signs of the three strips"},
              {"q1_m", "m", "input q1"}, {"psi1_rad", "rad", "input psi1"},
              {"q2_m", "m", "input q2"}, {"psi2_rad", "rad", "input psi2"},
              {"q3_m", "m", "input q3"}, {"psi3_rad", "rad", "input psi3"},
              {"K_xx_N_per_m", "N/m", "stiffness K = C^-1, entry xx"},
              {"K_xy_N_per_m", "N/m", "entry xy"},
              {"K_yx_N_per_m", "N/m", "entry yx"},
              {"K_yy_N_per_m", "N/m", "entry yy"},
              {"K_xphi_N_per_rad", "N/rad", "entry x phi"},
              {"K_yphi_N_per_rad", "N/rad", "entry y phi"},
              {"K_phix_N", "N", "entry phi x"},
              {"K_phiy_N", "N", "entry phi y"},
              {"K_phiphi_Nm_per_rad", "N m/rad", "entry phi phi"},
              {"stiffness_x_N_per_m", "N/m", "stiffness along x, 1 / C_xx (y and phi free)"},
              {"stiffness_y_N_per_m", "N/m", "stiffness along y, 1 / C_yy (x and phi free)"},
              {"stability_margin_Nm_per_rad", "N m/rad", "the analysis's stability margin (> 0: stable)"},
              {"pose_error_m", "m, rad", "round trip |pose reached - asked|_inf (empty for samples: exact by "
                                         "construction)"}});
  auto add = [&](const Point& p) {
    std::vector<CsvCell> row{p.kind, p.limb_order, p.bending};
    for (int i = 0; i < 6; ++i) row.push_back(p.inputs(i));
    const Eigen::Matrix3d& K = p.K;
    for (double v : {K(0, 0), K(0, 1), K(1, 0), K(1, 1), K(0, 2), K(1, 2), K(2, 0), K(2, 1), K(2, 2)})
      row.push_back(v);
    row.push_back(1.0 / p.C(0, 0));
    row.push_back(1.0 / p.C(1, 1));
    row.push_back(p.margin);
    row.push_back(p.pose_error);
    t.add(row);
  };
  for (const Point& p : samples) add(p);
  for (const Point& p : extremes) add(p);
  add(inverse_point);
  out.tables = {t};

  // Per limb order: counts and ranges of the samples.
  std::map<std::string, std::vector<const Point*>> by_order;
  for (const Point& p : samples) by_order[p.limb_order].push_back(&p);
  nlohmann::ordered_json orders = nlohmann::ordered_json::object();
  for (const auto& [order, ps] : by_order) {
    double kx_lo = INFINITY, kx_hi = 0, ky_lo = INFINITY, ky_hi = 0;
    for (const Point* p : ps) {
      kx_lo = std::min(kx_lo, 1 / p->C(0, 0)), kx_hi = std::max(kx_hi, 1 / p->C(0, 0));
      ky_lo = std::min(ky_lo, 1 / p->C(1, 1)), ky_hi = std::max(ky_hi, 1 / p->C(1, 1));
    }
    orders[order] = {{"stable_samples", ps.size()},
                     {"stiffness_x_N_per_m", {kx_lo, kx_hi}},
                     {"stiffness_y_N_per_m", {ky_lo, ky_hi}}};
  }

  const double x_lo = range.directions[0].least.stiffness, x_hi = range.directions[0].greatest.stiffness;
  const double y_lo = range.directions[1].least.stiffness, y_hi = range.directions[1].greatest.stiffness;
  const double inverse_x = 1.0 / inverse_point.C(0, 0);
  double worst_pose = 0;
  bool extremes_stable = true;
  for (const Point& p : extremes) {
    worst_pose = std::max(worst_pose, std::isfinite(p.pose_error) ? p.pose_error : INFINITY);
    extremes_stable &= p.stable && p.margin > 0;
  }
  out.summary["pose"] = {pose(0), pose(1), pose(2)};
  out.summary["load"] = {0.0, 0.0, 0.0};
  out.summary["sampled_equilibria"] = all.size();
  out.summary["positive_definite_samples"] = range.positive_samples;
  out.summary["stable_samples"] = samples.size();
  out.summary["limb_orders"] = orders;
  out.summary["stiffness_x_N_per_m"] = {{"least", x_lo}, {"greatest", x_hi}, {"ratio", x_hi / x_lo}};
  out.summary["stiffness_y_N_per_m"] = {{"least", y_lo}, {"greatest", y_hi}, {"ratio", y_hi / y_lo}};
  out.summary["max_stiffness_inverse_x_N_per_m"] = inverse_x;
  out.summary["extremes_worst_pose_error"] = worst_pose;
  out.summary["range_time_s"] = range.report.time_s;
  out.summary["inverse_time_s"] = inverse.report.time_s;

  out.claims.push_back({"variable stiffness at a fixed pose: the greatest stiffness along x is at least 10 times the "
                        "least (stable actuations within the limits)",
                        x_hi >= 10 * x_lo,
                        "1/C_xx from " + fmt(x_lo) + " to " + fmt(x_hi) + " N/m, ratio " + fmt(x_hi / x_lo)});
  out.claims.push_back({"the same along y: greatest / least >= 10", y_hi >= 10 * y_lo,
                        "1/C_yy from " + fmt(y_lo) + " to " + fmt(y_hi) + " N/m, ratio " + fmt(y_hi / y_lo)});
  // 1e-6 relative: the stationarity tolerances of two polished optima.
  out.claims.push_back({"the range's greatest along x is at least what the max-stiffness inverse reaches",
                        x_hi >= (1 - 1e-6) * inverse_x,
                        "range " + fmt(x_hi, 8) + " N/m, inverse " + fmt(inverse_x, 8) + " N/m"});
  out.claims.push_back({"every extreme round-trips: a stable equilibrium at the pose to 1e-8",
                        extremes_stable && worst_pose <= 1e-8,
                        "worst |pose error|_inf " + fmt(worst_pose, 3) + " [m, rad]; all stable: " +
                            (extremes_stable ? "yes" : "no")});

  std::ostringstream head;
  head << std::left << std::setw(12) << "limb order" << std::right << std::setw(9) << "samples" << std::setw(22)
       << "1/C_xx [N/m]" << std::setw(22) << "1/C_yy [N/m]";
  out.table_lines.push_back(head.str());
  for (const auto& [order, j] : orders.items()) {
    std::ostringstream os;
    os << std::left << std::setw(12) << order << std::right << std::setw(9) << j["stable_samples"].get<int>()
       << std::setw(22)
       << (fmt(j["stiffness_x_N_per_m"][0].get<double>(), 4) + " .. " + fmt(j["stiffness_x_N_per_m"][1].get<double>(), 4))
       << std::setw(22)
       << (fmt(j["stiffness_y_N_per_m"][0].get<double>(), 4) + " .. " + fmt(j["stiffness_y_N_per_m"][1].get<double>(), 4));
    out.table_lines.push_back(os.str());
  }
  std::ostringstream all_line;
  all_line << std::left << std::setw(12) << "range" << std::right << std::setw(9) << samples.size() << std::setw(22)
           << (fmt(x_lo) + " .. " + fmt(x_hi)) << std::setw(22) << (fmt(y_lo) + " .. " + fmt(y_hi));
  out.table_lines.push_back(all_line.str());
  out.table_lines.push_back("max-stiffness inverse along x: 1/C_xx = " + fmt(inverse_x, 6) + " N/m (range: " +
                            fmt(x_hi, 6) + " N/m)");
  out.figures = {"variable_stiffness.png"};
  out.ran = true;
  return out;
}

}  // namespace ppcm::experiments
