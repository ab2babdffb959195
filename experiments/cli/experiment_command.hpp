// `ppcm experiment NAME|all --out DIR`: the experiments of the README,
// computed through the library (experiments/lab), each into DIR/NAME: tidy
// CSV, summary.json and PNG figures. Exit status: 0 when every experiment
// ran (a claim the simulation does not reproduce is reported, not an error),
// 1 when one could not compute what it is for, 2 bad options.
#pragma once

#include <memory>
#include <optional>
#include <ostream>
#include <string>

#include "commands.hpp"

namespace CLI {
class App;
}

namespace ppcm::cli {

struct ExperimentArgs {
  std::string name;
  std::string out;
  std::optional<std::string> jobs;
  std::optional<std::string> shard;
  bool quick = false;
  bool no_plots = false;
};

struct ExperimentCommand {
  CLI::App* cmd = nullptr;
  std::shared_ptr<ExperimentArgs> args;
};

ExperimentCommand add_experiment_command(CLI::App& app, CommonOptions& common);
int run_experiment_command(const Model& model, const CommonOptions& common, const ExperimentCommand& command,
                           std::ostream& out);

}  // namespace ppcm::cli
