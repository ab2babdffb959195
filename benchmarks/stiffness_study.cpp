// Target-stiffness study: attainable targets by construction (the K of
// random stable loaded equilibria, each asked at its own pose with its own
// load; the inputs are hidden from the solver), solved cold through
// ppcm::solve_inverse by each strategy. Per strategy: how many meet the
// target (every relative error within 1 %), round-trip and are stable, and
// the distribution of the solve time. Writes JSON and a markdown table.
#include <algorithm>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "ppcm/problems/inverse_objectives.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/stiffness_targets.hpp"

using namespace ppcm;

namespace {

struct Strategy {
  std::string name;
  std::string solver;
  InverseSearch search;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ppcm target-stiffness study"};
  int count = 50, seed = 1, segments = 20, slow = 10, only = -1;
  GlobalSearchOptions global;
  global.use_cache = false;  // every solve cold
  std::string strategies_text, json_out, markdown_out;
  app.add_option("--targets", count, "attainable targets")->check(CLI::Range(1, 100000));
  app.add_option("--seed", seed, "seed of the std::mt19937");
  app.add_option("--segments", segments, "segments per strip")->check(CLI::Range(1, 5000));
  app.add_option("--slow-targets", slow, "targets for the slow strategies (nlopt-global)")->check(CLI::Range(0, 100000));
  app.add_option("--only", only, "solve only this target (0-based index among --targets)")->check(CLI::Range(0, 100000));
  app.add_option("--candidates", global.candidates, "the global search's candidates refined")->check(CLI::Range(1, 100000));
  app.add_option("--stressed-seeds", global.sampling.stressed_seeds, "the sampling's self-stressed seeds")
      ->check(CLI::Range(0, 100000));
  app.add_option("--quick-nodes", global.quick_nodes, "the global search's quick sampling (0: off)")
      ->check(CLI::Range(0, 1000000));
  app.add_option("--strategies", strategies_text, "comma-separated names (default: all)");
  app.add_option("--json", json_out, "write the results as JSON here");
  app.add_option("--markdown", markdown_out, "write the table as markdown here");
  CLI11_PARSE(app, argc, argv);

  const std::vector<Strategy> all = {
      {"global + ipopt (default)", "ipopt", InverseSearch::kAuto},
      {"global + nlopt", "nlopt", InverseSearch::kGlobal},
      {"global + ceres", "ceres", InverseSearch::kGlobal},
      {"ipopt local", "ipopt", InverseSearch::kLocal},
      {"nlopt local", "nlopt", InverseSearch::kLocal},
      {"ceres local", "ceres", InverseSearch::kLocal},
      {"nlopt-global", "nlopt-global", InverseSearch::kLocal},
  };
  std::vector<Strategy> chosen;
  if (strategies_text.empty()) {
    chosen = all;
  } else {
    std::stringstream ss(strategies_text);
    for (std::string n; std::getline(ss, n, ',');) {
      auto it = std::find_if(all.begin(), all.end(), [&](const Strategy& s) { return s.name == n || s.solver + (s.search == InverseSearch::kLocal ? " local" : "") == n; });
      if (it == all.end()) {
        std::cerr << "unknown strategy '" << n << "'\n";
        return 2;
      }
      chosen.push_back(*it);
    }
  }

  Model model = default_model();
  model.discretization.segments = segments;
  const std::vector<AttainableTarget> targets = attainable_targets(model, count, seed);

  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (const Strategy& s : chosen) {
    const int n = s.solver == "nlopt-global" ? std::min(slow, count) : count;
    if (n == 0) continue;
    int met = 0, answered = 0;
    std::vector<double> times, errors, sampling_times;
    int quick = 0;  // answers from the quick sampling
    for (int k = 0; k < n; ++k) {
      if (only >= 0 && k != only) continue;
      const AttainableTarget& t = targets[k];
      const auto objective = make_target_stiffness_objective(t.stiffness);
      InverseSolveOptions opt;
      opt.solver = s.solver;
      opt.search = s.search;
      opt.global = global;
      const InverseResult r = solve_inverse(model, t.pose, t.load, *objective, opt);
      times.push_back(r.report.time_s);
      if (r.global && r.global->sampling) sampling_times.push_back(r.global->sampling->time_s);
      quick += r.global && r.global->quick;
      // Judged independently of the status: the forward round trip's own
      // stiffness against the target, in every principal direction.
      const ForwardResult& e = r.equilibrium;
      double error = INFINITY;
      if (r.has_point && e.report.converged() && e.analysis.stable && e.analysis.stiffness &&
          r.pose_error.lpNorm<Eigen::Infinity>() <= 1e-8) {
        ++answered;
        error = stiffness_mismatch(*e.analysis.stiffness, t.stiffness).largest();
      }
      errors.push_back(error);
      const bool ok = error <= 0.01 && r.report.converged();
      met += ok;
      if (!ok) {  // what a failure looks like, to find it again (--only k)
        std::cerr << "  target " << k << " missed: " << r.report.message << " (error " << error << ", "
                  << r.report.time_s << " s)";
        // Whether the sampling came near the hidden inputs (input metric:
        // q / L, psi), and how good its best sample near them is.
        if (r.global && r.global->sampling) {
          const double L = characteristic_length(model);
          double nearest = INFINITY, value_there = INFINITY;
          for (const RedundancySample& smp : r.global->sampling->samples) {
            Inputs d = smp.y.head<6>() - t.inputs;
            for (int i = 0; i < 6; i += 2) d(i) /= L;
            if (d.lpNorm<Eigen::Infinity>() < nearest) {
              nearest = d.lpNorm<Eigen::Infinity>();
              value_there = INFINITY;
              if (smp.stiffness) value_there = stiffness_mismatch(*smp.stiffness, t.stiffness).largest();
            }
          }
          std::cerr << "; " << r.global->sampling->samples.size() << " samples, the nearest to the hidden inputs "
                    << nearest << " away (error there " << value_there << ")";
        }
        std::cerr << "\n";
      }
    }
    if (times.empty()) continue;
    std::vector<double> sorted = times;
    std::sort(sorted.begin(), sorted.end());
    auto quantile = [&](double q) { return sorted[std::min<size_t>(sorted.size() - 1, size_t(q * sorted.size()))]; };
    nlohmann::ordered_json row;
    row["strategy"] = s.name;
    row["targets"] = int(times.size());
    row["met"] = met;
    row["success_rate"] = double(met) / times.size();
    row["stable_round_trip"] = answered;
    row["median_time_s"] = quantile(0.5);
    row["p90_time_s"] = quantile(0.9);
    row["max_time_s"] = sorted.back();
    if (!sampling_times.empty()) {  // the global search's sampling of the redundancy, of the time above
      std::sort(sampling_times.begin(), sampling_times.end());
      row["median_sampling_time_s"] = sampling_times[sampling_times.size() / 2];
    }
    row["from_quick_sampling"] = quick;
    row["errors"] = errors;
    rows.push_back(row);
    std::cerr << s.name << ": " << met << "/" << times.size() << " met, median " << quantile(0.5) * 1e3 << " ms";
    if (row.contains("median_sampling_time_s"))
      std::cerr << " (sampling " << row["median_sampling_time_s"].get<double>() * 1e3 << " ms)";
    if (quick) std::cerr << ", " << quick << " from the quick sampling";
    std::cerr << "\n";
  }

  nlohmann::ordered_json out;
  out["segments"] = segments;
  out["targets"] = count;
  out["seed"] = seed;
  out["candidates"] = global.candidates;
  out["stressed_seeds"] = global.sampling.stressed_seeds;
  out["quick_nodes"] = global.quick_nodes;
  out["results"] = rows;
  std::ostringstream md;
  md << "| strategy | met (error <= 1 %) | success | median time [ms] | 90 % time [ms] | max time [ms] |\n"
     << "|---|---|---|---|---|---|\n";
  for (const auto& r : rows)
    md << "| " << r["strategy"].get<std::string>() << " | " << r["met"].get<int>() << "/" << r["targets"].get<int>()
       << " | " << std::fixed << std::setprecision(0) << 100.0 * r["success_rate"].get<double>() << " % | "
       << std::setprecision(1) << 1e3 * r["median_time_s"].get<double>() << " | " << 1e3 * r["p90_time_s"].get<double>()
       << " | " << 1e3 * r["max_time_s"].get<double>() << " |\n";
  std::cout << md.str();
  if (!json_out.empty()) std::ofstream(json_out) << out.dump(2) << "\n";
  if (!markdown_out.empty()) std::ofstream(markdown_out) << md.str();
  return 0;
}
