#include "experiment.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include "experiments.hpp"
#include "ppcm/core/model_json.hpp"

#ifndef PPCM_PLOT_DIR
#define PPCM_PLOT_DIR "experiments/plots"
#endif

namespace ppcm::experiments {

const std::vector<ExperimentEntry>& experiment_entries() {
  static const std::vector<ExperimentEntry> entries = {
      {"redundancy", "three stable input sets for one pose: stiff, soft, stiff along y and soft along x",
       "redundancy.py", run_redundancy},
      {"load-deflection", "the three sets under 0-6 N along +x and -y, by continuation (snaps included)",
       "load_deflection.py", run_load_deflection},
      {"variable-stiffness", "the attainable (K_xx, K_yy) at one pose over the stable actuations, per limb order",
       "variable_stiffness.py", run_variable_stiffness},
      {"reconfiguration", "a planned four-step change of limb order and bending, every point stable",
       "reconfiguration.py", run_reconfiguration},
      {"workspace", "the orientation range over a grid of positions, per limb order and for their union",
       "workspace.py", run_workspace},
      {"convergence", "the cantilever's tip error against the number of segments, and its order",
       "convergence.py", run_convergence},
      {"solvers", "every forward backend over seeded random inputs: success, agreement, iterations, time",
       "solvers.py", run_solvers},
  };
  return entries;
}

std::vector<std::string> experiment_names() {
  std::vector<std::string> names;
  for (const ExperimentEntry& e : experiment_entries()) names.push_back(e.name);
  return names;
}

const ExperimentEntry& experiment_entry(const std::string& name) {
  for (const ExperimentEntry& e : experiment_entries())
    if (e.name == name) return e;
  std::string known;
  for (const std::string& n : experiment_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown experiment '" + name + "' (known: " + known + ", all)");
}

std::filesystem::path default_plot_dir() {
  if (const char* dir = std::getenv("PPCM_PLOT_DIR")) return dir;
  return PPCM_PLOT_DIR;
}

namespace {
std::string shell_quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Runs `python script dir`; false with the script's output when it fails.
bool draw(const RunOptions& options, const std::string& script, const std::filesystem::path& dir,
          std::string* message) {
  const std::filesystem::path plot_dir = options.plot_dir.empty() ? default_plot_dir() : options.plot_dir;
  const std::filesystem::path path = plot_dir / script;
  if (!std::filesystem::exists(path)) {
    *message = "figure script " + path.string() + " not found (set PPCM_PLOT_DIR)";
    return false;
  }
  const std::string command =
      shell_quoted(options.python) + " " + shell_quoted(path.string()) + " " + shell_quoted(dir.string()) + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) {
    *message = "cannot run " + options.python;
    return false;
  }
  std::string output;
  char buf[512];
  while (std::fgets(buf, sizeof buf, pipe)) output += buf;
  const int status = pclose(pipe);
  if (status != 0) {
    *message = script + " failed: " + output;
    return false;
  }
  return true;
}
}  // namespace

RunRecord run_experiment(const ExperimentEntry& entry, ExperimentConfig config, const RunOptions& options) {
  RunRecord record;
  record.name = entry.name;
  config.out /= entry.name;
  std::filesystem::create_directories(config.out);
  Progress silent(nullptr, false);
  if (!config.progress) config.progress = &silent;
  const auto t0 = std::chrono::steady_clock::now();
  record.outcome = entry.run(config);
  record.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const ExperimentOutcome& outcome = record.outcome;

  nlohmann::ordered_json summary;
  summary["experiment"] = entry.name;
  summary["ran"] = outcome.ran;
  summary["message"] = outcome.message;
  summary["segments"] = config.model.discretization.segments;
  summary["quick"] = config.quick;
  summary["jobs"] = config.jobs;
  if (config.shard_count > 1) summary["shard"] = {config.shard_index, config.shard_count};
  summary["time_s"] = record.time_s;
  nlohmann::ordered_json claims = nlohmann::ordered_json::array();
  for (const Claim& c : outcome.claims) claims.push_back({{"statement", c.statement}, {"holds", c.holds}, {"numbers", c.numbers}});
  summary["claims"] = claims;
  summary["results"] = outcome.summary;
  nlohmann::ordered_json tables = nlohmann::ordered_json::array();
  for (const CsvTable& t : outcome.tables) {
    const std::filesystem::path file = config.out / (t.name() + ".csv");
    t.write(file);
    record.written.push_back(file);
    tables.push_back(t.describe());
  }
  summary["tables"] = tables;
  summary["model"] = model_to_json(config.model);
  const std::filesystem::path summary_file = config.out / "summary.json";
  {
    std::ofstream out(summary_file);
    out << summary.dump(2) << '\n';
    if (!out) throw std::runtime_error("cannot write " + summary_file.string());
  }
  record.written.push_back(summary_file);

  if (options.plots && outcome.ran && !entry.plot_script.empty()) {
    record.plots_drawn = draw(options, entry.plot_script, config.out, &record.plot_message);
    for (const std::string& f : outcome.figures) {
      const std::filesystem::path file = config.out / f;
      if (std::filesystem::exists(file)) {
        record.written.push_back(file);
      } else if (record.plots_drawn) {
        record.plots_drawn = false;
        record.plot_message = entry.plot_script + " did not write " + f;
      }
    }
  } else if (!options.plots) {
    record.plot_message = "figures not drawn (--no-plots)";
  }
  return record;
}

}  // namespace ppcm::experiments
