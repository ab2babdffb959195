// Convergence study: every backend, from the home configuration (continuation
// by ppcm::solve_forward), over a fixed seeded set of random inputs within
// the limits. Per backend: success rate, iterations, time, and agreement with
// `newton` where both converge. Writes JSON (for the floors check) and a
// markdown table (for the README).
#include <algorithm>
#include <chrono>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <random>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "ppcm/solvers/forward_solve.hpp"

using namespace ppcm;

int main(int argc, char** argv) {
  CLI::App app{"ppcm convergence study"};
  int samples = 1000, seed = 1, segments = 20;
  std::string backends_text, json_out, markdown_out;
  app.add_option("--samples", samples, "random inputs")->check(CLI::Range(1, 1000000));
  app.add_option("--seed", seed, "seed of the std::mt19937");
  app.add_option("--segments", segments, "segments per strip")->check(CLI::Range(1, 5000));
  app.add_option("--backends", backends_text, "comma-separated (default: all)");
  app.add_option("--json", json_out, "write the results as JSON here");
  app.add_option("--markdown", markdown_out, "write the table as markdown here");
  CLI11_PARSE(app, argc, argv);

  std::vector<std::string> backends = forward_backend_names();
  if (!backends_text.empty()) {
    backends.clear();
    std::stringstream ss(backends_text);
    for (std::string b; std::getline(ss, b, ',');) backends.push_back(b);
  }
  Model model = default_model();
  model.discretization.segments = segments;
  std::mt19937 rng(seed);
  std::vector<Inputs> inputs(samples);
  for (Inputs& u : inputs)
    for (int i = 0; i < 6; ++i) {
      const Range& r = i % 2 == 0 ? model.prismatic_limits : model.revolute_limits;
      u(i) = std::uniform_real_distribution<double>(r.min, r.max)(rng);
    }

  // The poses newton reaches: the reference for agreement.
  auto run = [&](const std::string& name, std::vector<std::optional<Pose>>* poses) {
    nlohmann::ordered_json row;
    int ok = 0;
    long iterations = 0;
    std::vector<double> times;
    ForwardSolveOptions opt;
    opt.solver = name;
    const int np = model.passive_joints_per_limb();
    for (int k = 0; k < samples; ++k) {
      const ForwardResult r = solve_forward(model, inputs[k], Wrench::Zero(), opt);
      times.push_back(r.report.time_s);
      if (!r.report.converged()) {
        (*poses)[k].reset();
        continue;
      }
      ++ok;
      iterations += r.report.iterations;
      (*poses)[k] = r.state.segment<3>(3 * np + 9);
    }
    std::sort(times.begin(), times.end());
    row["backend"] = name;
    row["samples"] = samples;
    row["converged"] = ok;
    row["success_rate"] = double(ok) / samples;
    row["mean_iterations"] = ok ? double(iterations) / ok : 0.0;
    row["median_time_s"] = times[times.size() / 2];
    return row;
  };

  std::vector<std::optional<Pose>> reference(samples), poses(samples);
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  rows.push_back(run("newton", &reference));
  rows.back()["agreement_with_newton"] = 1.0;
  for (const std::string& name : backends) {
    if (name == "newton") continue;
    nlohmann::ordered_json row = run(name, &poses);
    int both = 0, agree = 0;
    for (int k = 0; k < samples; ++k)
      if (reference[k] && poses[k]) {
        ++both;
        // Both converged to their residual criterion (1e-8 at the loosest):
        // the same equilibrium agrees to ~1e-6; a different branch by far more.
        agree += (*reference[k] - *poses[k]).lpNorm<Eigen::Infinity>() < 1e-6;
      }
    row["both_converged"] = both;
    row["agreement_with_newton"] = both ? double(agree) / both : 0.0;
    rows.push_back(row);
  }

  nlohmann::ordered_json out;
  out["segments"] = segments;
  out["samples"] = samples;
  out["seed"] = seed;
  out["results"] = rows;
  std::ostringstream md;
  md << "| backend | converged | success | mean iterations | median time [ms] | same equilibrium as newton |\n"
     << "|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    md << "| " << r["backend"].get<std::string>() << " | " << r["converged"].get<int>() << "/" << samples << " | "
       << std::fixed << std::setprecision(1) << 100.0 * r["success_rate"].get<double>() << " % | "
       << r["mean_iterations"].get<double>() << " | " << std::setprecision(2)
       << 1e3 * r["median_time_s"].get<double>() << " | " << std::setprecision(1)
       << 100.0 * r["agreement_with_newton"].get<double>() << " % |\n";
  }
  std::cout << md.str();
  if (!json_out.empty()) std::ofstream(json_out) << out.dump(2) << "\n";
  if (!markdown_out.empty()) std::ofstream(markdown_out) << md.str();
  return 0;
}
