// The subcommands of `ppcm`, each a function from parsed arguments to an
// exit status; they throw UsageError / ModelError / InputError for exit 2.
#pragma once

#include <optional>
#include <ostream>
#include <string>
#include <vector>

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

// How a solving command chooses its start equilibrium (forward, path).
struct StartArgs {
  std::string solver = "newton";
  std::optional<std::string> guess_pose;
  std::optional<std::string> guess_file;
  std::optional<std::string> bending;
};

struct ForwardArgs {
  std::string inputs;
  std::optional<std::string> load;
  StartArgs start;
};

struct ModesArgs {
  std::string inputs;
  std::optional<std::string> load;
  std::string solver = "newton";
  std::optional<std::string> time_limit;
};

struct PathArgs {
  std::string inputs;
  std::optional<std::string> load;
  std::optional<std::string> to_inputs;
  std::optional<std::string> to_load;
  std::optional<std::string> steps;
  std::optional<std::string> time_limit;
  StartArgs start;
};

struct InverseArgs {
  std::string pose;
  std::optional<std::string> load;
  std::string objective = "nearest";
  std::optional<std::string> target_stiffness;
  std::optional<std::string> direction;
  std::optional<std::string> start_inputs;
  std::string solver;
  std::string search = "auto";
};

struct StiffnessRangeArgs {
  std::string pose;
  std::optional<std::string> load;
  std::optional<std::string> direction;
  bool samples = false;
};

// "a|b|c", for the choices in --help.
std::string choices(const std::vector<std::string>& names);

// The model of --model (or the embedded default) with the overrides applied.
Model load_model(const CommonOptions& common);

int run_model(const Model& model, std::ostream& out);
void add_start_options(CLI::App* cmd, StartArgs& args);
int run_forward(const Model& model, const CommonOptions& common, const ForwardArgs& args, std::ostream& out);
void add_modes_options(CLI::App* cmd, ModesArgs& args);
int run_modes(const Model& model, const CommonOptions& common, const ModesArgs& args, std::ostream& out);
void add_path_options(CLI::App* cmd, PathArgs& args);
int run_path(const Model& model, const CommonOptions& common, const PathArgs& args, std::ostream& out);
void add_inverse_options(CLI::App* cmd, InverseArgs& args);
int run_inverse(const Model& model, const CommonOptions& common, const InverseArgs& args, std::ostream& out);
void add_stiffness_range_options(CLI::App* cmd, StiffnessRangeArgs& args);
int run_stiffness_range(const Model& model, const CommonOptions& common, const StiffnessRangeArgs& args,
                        std::ostream& out);

}  // namespace ppcm::cli
