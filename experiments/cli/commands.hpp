// The subcommands of `ppcm`, each a function from parsed arguments to an
// exit status; they throw UsageError / ModelError / InputError for exit 2.
#pragma once

#include <optional>
#include <ostream>
#include <string>

#include "ppcm/core/model.hpp"

namespace CLI {
class App;
}

namespace ppcm::cli {

struct CommonOptions {
  std::string model_file;
  std::optional<std::string> segments;
  bool axial_compliance = false;
  bool json = false;
};

struct ForwardArgs {
  std::string inputs;
  std::optional<std::string> load;
  std::string solver = "newton";
  std::optional<std::string> guess_pose;
};

struct InverseArgs {
  std::string pose;
  std::optional<std::string> load;
  std::string objective = "nearest";
  std::optional<std::string> target_stiffness;
  std::optional<std::string> direction;
  std::optional<std::string> start_inputs;
  std::string solver;
};

// The model of --model (or the embedded default) with the overrides applied.
Model load_model(const CommonOptions& common);

int run_model(const Model& model, std::ostream& out);
int run_forward(const Model& model, const CommonOptions& common, const ForwardArgs& args, std::ostream& out);
void add_inverse_options(CLI::App* cmd, InverseArgs& args);
int run_inverse(const Model& model, const CommonOptions& common, const InverseArgs& args, std::ostream& out);

}  // namespace ppcm::cli
