// solvers: every forward backend of the registry over one fixed, seeded set
// of random inputs within the limits, each solved from the straight
// configuration by solve_forward's continuation (as
// benchmarks/convergence_study.cpp: std::mt19937 seed 1, the same draws, so
// the first samples are the study's). Per backend: success, agreement with
// newton, iterations, time, and the median time against newton's on the
// same samples in the same run.
//
// The slow backends take the first part of the set only (the same inputs):
// ceres-numeric (central-difference Jacobians, ~50 ms a solve) and
// nlopt-auglag (penalty continuation, ~200 ms a solve). nlopt-global is an
// inverse backend only (a multistart over the redundancy), not in the
// forward registry, so it is not here.
//
// Agreement. Where both converge, the pose difference |pose - newton's|_inf
// tells the same equilibrium (round-off and the residual tolerances, far
// below 1e-6) from another equilibrium of the same inputs (another working
// mode, by far more: a valid answer, not an error). 1e-6 separates the two,
// as in the study; the same equilibrium is then asked to agree to 1e-8.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <random>
#include <sstream>

#include "experiments.hpp"
#include "parallel.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/registry.hpp"

namespace ppcm::experiments {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kSameEquilibrium = 1e-6;  // [m, rad]: below, the same equilibrium
// The same equilibrium must agree to 1e-8 [m, rad] for the backends that
// stop at |r|_inf <= 1e-10 (newton-dense, ceres*, ipopt), and to 1e-6 for
// those whose floor is 1e-8 (nlopt*, registry.cpp: NLopt's floors).
double agreement_tolerance(const ForwardBackendEntry& e) { return e.defaults.residual_tolerance <= 1e-10 ? 1e-8 : 1e-6; }

struct Sample {
  bool converged = false;
  std::string status;
  int iterations = 0;
  int continuation_steps = 0;
  double time_s = kNaN;
  Pose pose = Pose::Constant(kNaN);
  std::string bending;  // e.g. "+-+"
  std::string limb_order;
  double margin = kNaN;
};

double quantile(std::vector<double> v, double p) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  // Linear interpolation between order statistics.
  const double pos = p * (v.size() - 1);
  const std::size_t lo = std::size_t(std::floor(pos)), hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}

std::string fmt(double v, int digits = 3) {
  std::ostringstream os;
  os << std::setprecision(digits) << v;
  return os.str();
}

}  // namespace

ExperimentOutcome run_solvers(const ExperimentConfig& config) {
  ExperimentOutcome out;
  const Model& model = config.model;
  const int samples = config.quick ? 12 : 300;
  // How many of the samples each backend takes (the first ones).
  auto samples_of = [&](const std::string& name) {
    if (name == "newton" || name == "newton-dense") return samples;
    if (name == "ceres-numeric" || name == "nlopt-auglag") return config.quick ? 3 : 40;
    return config.quick ? 6 : samples;
  };

  std::mt19937 rng(1);
  std::vector<Inputs> inputs(samples);
  for (Inputs& u : inputs)
    for (int i = 0; i < 6; ++i) {
      const Range& r = i % 2 == 0 ? model.prismatic_limits : model.revolute_limits;
      u(i) = std::uniform_real_distribution<double>(r.min, r.max)(rng);
    }

  const auto manipulator = make_manipulator(model);
  const ForwardLayout FL{model.passive_joints_per_limb()};
  const std::vector<ForwardBackendEntry>& entries = forward_backends();
  std::vector<std::string> names;
  for (const ForwardBackendEntry& e : entries)
    if (e.name == "newton") names.insert(names.begin(), e.name);  // newton first: the reference
    else names.push_back(e.name);

  std::vector<std::vector<Sample>> results(names.size());
  long total = 0;
  for (const std::string& n : names) total += samples_of(n);
  config.progress->start("solvers: forward solves", total);
  for (std::size_t b = 0; b < names.size(); ++b) {
    const std::string& name = names[b];
    const ForwardBackendEntry& entry = forward_backend(name);
    const int count = samples_of(name);
    results[b].resize(count);
    ForwardSolveOptions opt;
    opt.solver = name;
    try {
      parallel_for(entry.thread_safe ? config.jobs : 1, count, [&](long k) {
        const ForwardResult r = solve_forward(manipulator, inputs[k], Wrench::Zero(), opt);
        Sample& s = results[b][k];
        s.converged = r.report.converged();
        s.status = to_string(r.report.status);
        s.iterations = r.report.iterations;
        s.continuation_steps = r.continuation_steps;
        s.time_s = r.report.time_s;
        if (s.converged) {
          s.pose = r.state.segment<3>(FL.pose());
          s.margin = r.analysis.stability_margin;
          s.limb_order = limb_order(inputs[k]);
          if (r.shape)
            for (int j = 0; j < 3; ++j) s.bending += r.shape->bending[j] > 0 ? '+' : r.shape->bending[j] < 0 ? '-' : '0';
        }
        config.progress->tick();
      });
    } catch (const std::exception& e) {
      config.progress->finish();
      out.ran = false;
      out.message = "backend " + name + " threw: " + e.what();
      return out;
    }
  }
  config.progress->finish();
  const std::vector<Sample>& newton = results[0];

  CsvTable runs("solvers_samples",
                {{"backend", "", "forward backend (registry name)"},
                 {"sample", "1", "index into the seeded input set (std::mt19937 seed 1)"},
                 {"q1_m", "m", "input q1"}, {"psi1_rad", "rad", "input psi1"},
                 {"q2_m", "m", "input q2"}, {"psi2_rad", "rad", "input psi2"},
                 {"q3_m", "m", "input q3"}, {"psi3_rad", "rad", "input psi3"},
                 {"status", "", "solve_forward's status (converged: a stable equilibrium, |r|_inf within tolerance)"},
                 {"converged", "1", "1 if converged"},
                 {"iterations", "1", "iterations over the whole continuation"},
                 {"continuation_steps", "1", "continuation steps from the straight configuration"},
                 {"time_s", "s", "wall time of the solve (continuation and analysis)"},
                 {"pose_x_m", "m", "platform x (empty: no answer)"},
                 {"pose_y_m", "m", "platform y"},
                 {"pose_phi_rad", "rad", "platform angle"},
                 {"bending", "", "bending signs of the three strips"},
                 {"stability_margin_Nm_per_rad", "N m/rad", "the analysis's stability margin"},
                 {"pose_difference_m", "m, rad", "|pose - newton's pose|_inf where both converged"},
                 {"same_equilibrium", "1", "1: within 1e-6 of newton's pose, 0: another equilibrium, empty: n/a"}});
  CsvTable per_backend("solvers",
                       {{"backend", "", "forward backend (registry name)"},
                        {"thread_safe", "1", "1: run over the jobs' threads, 0: on one thread (Ipopt's MUMPS)"},
                        {"threads", "1", "threads this backend ran on"},
                        {"samples", "1", "inputs tried (the first of the seeded set)"},
                        {"converged", "1", "inputs with a converged, stable equilibrium"},
                        {"success_rate", "1", "converged / samples"},
                        {"both_converged", "1", "samples where this backend and newton both converged"},
                        {"same_equilibrium", "1", "of those, within 1e-6 of newton's pose"},
                        {"agreement_rate", "1", "same_equilibrium / both_converged"},
                        {"residual_tolerance", "mixed", "the backend's |r|_inf tolerance (N, N m, m, rad: all O(1))"},
                        {"agreement_tolerance_m", "m, rad", "the same equilibrium must agree to this (1e-8; 1e-6 where the "
                                                            "residual tolerance is 1e-8)"},
                        {"max_pose_difference_same_m", "m, rad", "largest |pose difference|_inf among the same equilibria"},
                        {"min_pose_difference_other_m", "m, rad", "smallest |pose difference|_inf among other equilibria"},
                        {"other_bending", "1", "other equilibria whose bending signs differ from newton's"},
                        {"median_iterations", "1", "median iterations of the converged solves"},
                        {"median_time_s", "s", "median wall time of a solve (all samples tried)"},
                        {"p90_time_s", "s", "90th percentile of the wall time"},
                        {"newton_median_time_s", "s", "newton's median time over the same samples"},
                        {"time_ratio_to_newton", "1", "median_time_s / newton_median_time_s"}});

  nlohmann::ordered_json jb = nlohmann::ordered_json::array();
  bool all_agree_same = true, all_same = true;
  double worst_same = 0, worst_loose = 0;
  std::string not_same;
  for (std::size_t b = 0; b < names.size(); ++b) {
    const std::string& name = names[b];
    const ForwardBackendEntry& entry = forward_backend(name);
    const std::vector<Sample>& rs = results[b];
    const int count = int(rs.size());
    int ok = 0, both = 0, same = 0, other_bending = 0;
    double max_same = 0, min_other = INFINITY;
    std::vector<double> times, newton_times, iterations;
    for (int k = 0; k < count; ++k) {
      const Sample& s = rs[k];
      times.push_back(s.time_s);
      newton_times.push_back(newton[k].time_s);
      double diff = kNaN;
      long long is_same = -1;
      if (s.converged) {
        ++ok;
        iterations.push_back(s.iterations);
      }
      if (s.converged && newton[k].converged) {
        ++both;
        diff = (s.pose - newton[k].pose).lpNorm<Eigen::Infinity>();
        is_same = diff <= kSameEquilibrium;
        if (is_same) {
          ++same;
          max_same = std::max(max_same, diff);
        } else {
          min_other = std::min(min_other, diff);
          other_bending += s.bending != newton[k].bending;
        }
      }
      std::vector<CsvCell> row{name, static_cast<long long>(k)};
      for (int i = 0; i < 6; ++i) row.push_back(inputs[k](i));
      row.insert(row.end(), {s.status, static_cast<long long>(s.converged), static_cast<long long>(s.iterations),
                             static_cast<long long>(s.continuation_steps), s.time_s, s.pose(0), s.pose(1), s.pose(2),
                             s.bending, s.margin, diff});
      row.push_back(is_same < 0 ? CsvCell(std::string()) : CsvCell(is_same));
      runs.add(row);
    }
    const double med = quantile(times, 0.5), p90 = quantile(times, 0.9), newton_med = quantile(newton_times, 0.5);
    const double med_it = quantile(iterations, 0.5);
    const int threads = entry.thread_safe ? std::max(1, config.jobs) : 1;
    per_backend.add({name, static_cast<long long>(entry.thread_safe), static_cast<long long>(threads),
                     static_cast<long long>(count), static_cast<long long>(ok), double(ok) / count,
                     static_cast<long long>(both), static_cast<long long>(same), both ? double(same) / both : kNaN,
                     entry.defaults.residual_tolerance, agreement_tolerance(entry), same ? max_same : kNaN, std::isfinite(min_other) ? min_other : kNaN,
                     static_cast<long long>(other_bending), med_it, med, p90, newton_med, med / newton_med});
    nlohmann::ordered_json j;
    j["backend"] = name;
    j["samples"] = count;
    j["threads"] = threads;
    j["success_rate"] = double(ok) / count;
    j["both_converged"] = both;
    j["same_equilibrium"] = same;
    j["agreement_rate"] = both ? nlohmann::ordered_json(double(same) / both) : nlohmann::ordered_json();
    j["max_pose_difference_same"] = same ? nlohmann::ordered_json(max_same) : nlohmann::ordered_json();
    j["agreement_tolerance"] = agreement_tolerance(entry);
    j["other_equilibria"] = both - same;
    j["median_iterations"] = std::isfinite(med_it) ? nlohmann::ordered_json(med_it) : nlohmann::ordered_json();
    j["median_time_s"] = med;
    j["p90_time_s"] = p90;
    j["time_ratio_to_newton"] = med / newton_med;
    jb.push_back(j);
    if (b > 0) {
      if (same && max_same > agreement_tolerance(entry)) all_agree_same = false;
      if (agreement_tolerance(entry) <= 1e-8) worst_same = std::max(worst_same, same ? max_same : 0.0);
      else worst_loose = std::max(worst_loose, same ? max_same : 0.0);
      if (same < both) {
        all_same = false;
        not_same += (not_same.empty() ? "" : ", ") + name + " " + std::to_string(both - same) + "/" +
                    std::to_string(both) + " (" + std::to_string(other_bending) + " with other bending)";
      }
    }
  }
  out.tables = {per_backend, runs};

  int newton_ok = 0;
  for (const Sample& s : newton) newton_ok += s.converged;
  const double newton_rate = double(newton_ok) / samples;
  out.summary["samples"] = samples;
  out.summary["seed"] = 1;
  out.summary["same_equilibrium_threshold"] = kSameEquilibrium;
  out.summary["newton_success_rate"] = newton_rate;
  out.summary["worst_pose_difference_same_equilibrium"] = worst_same;
  out.summary["backends"] = jb;
  out.summary["not_in_this_experiment"] =
      "nlopt-global: an inverse backend only (multistart over the redundancy), not a forward backend";

  // The README's study (the same seed, 1000 samples): newton converged on every one.
  out.claims.push_back({"newton converges on every sample (README's study: 1000/1000 with this seed)",
                        newton_ok == samples,
                        std::to_string(newton_ok) + "/" + std::to_string(samples) + " = " +
                            fmt(100 * newton_rate, 4) + " %"});
  out.claims.push_back({"where a backend reaches newton's equilibrium (poses within 1e-6), the poses agree to 1e-8 "
                        "(to 1e-6 for nlopt and nlopt-auglag, whose residual tolerance is 1e-8, not 1e-10)",
                        all_agree_same,
                        "largest pose difference among the same equilibria: " + fmt(worst_same, 3) +
                            " [m, rad] for the 1e-10 backends, " + fmt(worst_loose, 3) + " for the NLopt ones"});
  out.claims.push_back({"every other backend reaches newton's equilibrium wherever both converge",
                        all_same,
                        all_same ? "no other equilibrium found"
                                 : "other equilibria of the same inputs (valid, stable; another working mode): " +
                                       not_same});

  std::ostringstream head;
  head << std::left << std::setw(15) << "backend" << std::right << std::setw(10) << "success" << std::setw(11)
       << "same eq." << std::setw(12) << "max diff" << std::setw(9) << "iters" << std::setw(12) << "median ms"
       << std::setw(10) << "p90 ms" << std::setw(10) << "x newton";
  out.table_lines.push_back(head.str());
  for (std::size_t r = 0; r < per_backend.rows(); ++r) {
    std::ostringstream os;
    const auto num = [&](const char* c) { return per_backend.number(r, c); };
    os << std::left << std::setw(15) << std::get<std::string>(per_backend.at(r, "backend")) << std::right
       << std::setw(10)
       << (std::to_string(std::get<long long>(per_backend.at(r, "converged"))) + "/" +
           std::to_string(std::get<long long>(per_backend.at(r, "samples"))))
       << std::setw(11)
       << (std::to_string(std::get<long long>(per_backend.at(r, "same_equilibrium"))) + "/" +
           std::to_string(std::get<long long>(per_backend.at(r, "both_converged"))))
       << std::setw(12) << std::setprecision(2) << num("max_pose_difference_same_m") << std::setw(9)
       << std::setprecision(4) << num("median_iterations") << std::setprecision(3) << std::setw(12) << 1e3 * num("median_time_s")
       << std::setw(10) << 1e3 * num("p90_time_s") << std::setw(10) << num("time_ratio_to_newton");
    out.table_lines.push_back(os.str());
  }
  out.table_lines.push_back("success: converged to a stable equilibrium; same eq.: within 1e-6 of newton's pose where "
                            "both converged; times per solve on " + std::to_string(std::max(1, config.jobs)) +
                            " thread(s) (ipopt on 1)");
  out.figures = {"solvers.png"};
  out.ran = true;
  return out;
}

}  // namespace ppcm::experiments
