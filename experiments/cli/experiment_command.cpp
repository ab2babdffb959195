#include "experiment_command.hpp"

#include <iomanip>
#include <iostream>
#include <sstream>
#include <thread>

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "arguments.hpp"
#include "experiment.hpp"

namespace ppcm::cli {

ExperimentCommand add_experiment_command(CLI::App& app, CommonOptions& common) {
  ExperimentCommand c;
  c.args = std::make_shared<ExperimentArgs>();
  ExperimentArgs& a = *c.args;
  std::string names;
  for (const std::string& n : experiments::experiment_names()) names += n + "|";
  CLI::App* cmd = app.add_subcommand(
      "experiment", "run an experiment of the README (or all): tidy CSV, summary.json and PNG figures in DIR/NAME");
  cmd->add_option("name", a.name, names + "all")->required()->type_name("NAME");
  cmd->add_option("--out", a.out, "directory to write into (created; each experiment in its own subdirectory)")
      ->required()
      ->type_name("DIR");
  cmd->add_option("--model", common.model_file, "model JSON file (default: the embedded model)")->type_name("FILE");
  cmd->add_option("--segments", common.segments, "segments per strip, 1 to 5000 (default: the model's, 20 embedded)")
      ->type_name("N");
  cmd->add_option("--jobs", a.jobs, "J threads for the parallel parts, 1 to 256 (default: the number of cores)")
      ->type_name("J");
  cmd->add_option("--shard", a.shard,
                  "i/N: workspace only, the grid points whose index % N == i (a cluster array; "
                  "writes DIR/workspace-shard-i-of-N)")
      ->type_name("I/N");
  cmd->add_flag("--quick", a.quick, "the small configuration of the tests (coarse grids, few points)");
  cmd->add_flag("--no-plots", a.no_plots, "write the CSV and JSON only, no figures");
  cmd->footer(
      "Examples:\n"
      "  ppcm experiment all --out results/\n"
      "  ppcm experiment load-deflection --out results/ --segments 10\n"
      "  ppcm experiment workspace --out results/ --shard 3/8 --jobs 2\n\n" +
      app.get_footer());
  c.cmd = cmd;
  return c;
}

int run_experiment_command(const Model& model, const CommonOptions&, const ExperimentCommand& command,
                           std::ostream& out) {
  const ExperimentArgs& a = *command.args;
  std::vector<const experiments::ExperimentEntry*> entries;
  if (a.name == "all") {
    for (const auto& e : experiments::experiment_entries()) entries.push_back(&e);
  } else {
    try {
      entries.push_back(&experiments::experiment_entry(a.name));
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  }
  experiments::ExperimentConfig config;
  config.model = model;
  config.out = a.out;
  config.quick = a.quick;
  config.jobs = a.jobs ? parse_int("--jobs", *a.jobs, 1, 256) : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (a.shard) {
    if (a.name != "workspace") throw UsageError("--shard splits the workspace experiment only (got experiment '" + a.name + "')");
    std::tie(config.shard_index, config.shard_count) = parse_shard(*a.shard);
  }
  if (a.out.empty()) throw UsageError("--out needs a directory (got '')");
  experiments::Progress progress(&std::cerr, isatty(STDERR_FILENO) != 0);  // a log gets whole lines
  config.progress = &progress;
  experiments::RunOptions options;
  options.plots = !a.no_plots;

  int status = 0;
  std::vector<std::filesystem::path> written;
  for (const experiments::ExperimentEntry* entry : entries) {
    experiments::ExperimentConfig c = config;
    std::cerr << "experiment " << entry->name << " ...\n";
    experiments::ExperimentEntry e = *entry;  // a shard writes its own directory
    if (c.shard_count > 1)
      e.name = entry->name + "-shard-" + std::to_string(c.shard_index) + "-of-" + std::to_string(c.shard_count);
    experiments::RunRecord r;
    try {
      r = experiments::run_experiment(e, c, options);
    } catch (const std::invalid_argument& err) {
      throw UsageError(entry->name + ": " + err.what());
    }
    out << "== " << entry->name << " (" << std::fixed << std::setprecision(1) << r.time_s << " s) ==\n";
    out.unsetf(std::ios::floatfield);
    if (!r.outcome.ran) {
      status = 1;
      out << "did not run: " << r.outcome.message << "\n";
    } else if (!r.outcome.message.empty()) {
      out << r.outcome.message << "\n";
    }
    for (const std::string& line : r.outcome.table_lines) out << line << "\n";
    for (const experiments::Claim& claim : r.outcome.claims)
      out << (claim.holds ? "  holds:   " : "  differs: ") << claim.statement << " (" << claim.numbers << ")\n";
    if (!r.plots_drawn && !r.plot_message.empty()) out << "figures: " << r.plot_message << "\n";
    written.insert(written.end(), r.written.begin(), r.written.end());
    out << "\n";
  }
  out << "wrote:\n";
  for (const auto& f : written) out << "  " << f.string() << "\n";
  return status;
}

}  // namespace ppcm::cli
