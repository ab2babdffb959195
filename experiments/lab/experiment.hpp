// An experiment of `ppcm experiment` (docs/cli.md): a computation through the
// library that writes tidy CSV tables, a JSON summary and PNG figures into
// its own directory, and states the claims it checks with their numbers.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "csv_table.hpp"
#include "ppcm/core/model.hpp"
#include "progress.hpp"

namespace ppcm::experiments {

struct ExperimentConfig {
  Model model;                  // the default model (or --model), --segments applied
  std::filesystem::path out;    // this experiment's directory (created by run_experiment)
  int jobs = 1;                 // threads for the parallel parts (Newton backends only)
  bool quick = false;           // the small configuration of the tests: coarse grids, few points
  int shard_index = 0;          // workspace: this process computes shard shard_index of shard_count
  int shard_count = 1;
  Progress* progress = nullptr; // where long loops report (never null inside run_experiment)
};

// A claim the experiment checks, e.g. "set 1 is stiffer than set 2 along x":
// whether the simulation agrees, and the numbers that decide it.
struct Claim {
  std::string statement;
  bool holds = false;
  std::string numbers;
};

struct ExperimentOutcome {
  // False: the experiment could not compute what it is for (a solve failed
  // where it must not); `message` says which and why. Claims that do not
  // hold are findings, not failures.
  bool ran = false;
  std::string message;
  std::vector<CsvTable> tables;          // written as <name>.csv
  nlohmann::ordered_json summary = nlohmann::ordered_json::object();  // experiment-specific numbers
  std::vector<Claim> claims;
  std::vector<std::string> table_lines;  // the short summary printed for people
  std::vector<std::string> figures;      // PNG file names the plot script writes
};

struct ExperimentEntry {
  std::string name;     // e.g. "load-deflection"
  std::string summary;  // one line for --help
  std::string plot_script;  // in experiments/plots/, empty: no figure
  std::function<ExperimentOutcome(const ExperimentConfig&)> run;
};

// Every experiment, in the order `all` runs them.
const std::vector<ExperimentEntry>& experiment_entries();
std::vector<std::string> experiment_names();
// Throws std::invalid_argument naming an unknown experiment and the known ones.
const ExperimentEntry& experiment_entry(const std::string& name);

struct RunOptions {
  bool plots = true;                         // run the figure script
  std::string python = "/usr/bin/python3";  // with matplotlib (Debian's)
  std::filesystem::path plot_dir;            // default: the source tree's experiments/plots
};

struct RunRecord {
  std::string name;
  ExperimentOutcome outcome;
  std::vector<std::filesystem::path> written;  // every file written, figures included
  bool plots_drawn = false;
  std::string plot_message;  // why figures are missing, when they are
  double time_s = 0.0;
};

// Runs one experiment into config.out / entry.name: computes, writes the
// CSV tables, summary.json (the summary, the claims, the tables' columns with
// units, the configuration, the time) and then the figures.
RunRecord run_experiment(const ExperimentEntry& entry, ExperimentConfig config, const RunOptions& options);

// The directory of the figure scripts: $PPCM_PLOT_DIR, else the source tree's.
std::filesystem::path default_plot_dir();

}  // namespace ppcm::experiments
