// The subcommands of `ppcm`, each a function from parsed arguments to an
// exit status; they throw UsageError / ModelError / InputError for exit 2.
#pragma once

#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "ppcm/core/model.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/solve_report.hpp"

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

// Not flags: how `ppcm batch` (batch.hpp) solves a question in place of the
// command's own solve (forward: given as `cold`; inverse: solve_inverse with
// `options`), which it falls back on when its warm start does not hold.
using ForwardSolveHook = std::function<ForwardResult(const Inputs& inputs, const Wrench& load, const Deadline& deadline,
                                                      const std::function<ForwardResult()>& cold)>;
using InverseSolveHook = std::function<InverseResult(const Pose& pose, const Wrench& load,
                                                      const InverseObjective& objective, const InverseSolveOptions& options)>;

struct ForwardArgs {
  std::string inputs;
  std::optional<std::string> load;
  StartArgs start;
  std::optional<std::string> time_limit;
  bool cold = false;       // no untimed warm-up before the timed solve
  ForwardSolveHook solve;  // empty: the start options' solve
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
  std::optional<std::string> snap_solver;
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
  std::optional<std::string> time_limit;
  InverseSolveHook solve;  // empty: solve_inverse
};

struct StiffnessRangeArgs {
  std::string pose;
  std::optional<std::string> load;
  std::optional<std::string> direction;
  bool samples = false;
  std::optional<std::string> time_limit;
};

// "a|b|c", for the choices in --help.
std::string choices(const std::vector<std::string>& names);

// --time-limit S, on every solving command: one help text, one parser.
// parse_time_limit gives S [s] (0 without the option; UsageError unless S
// is a number > 0). The solvers get the first 90 % of S from now
// (solve_deadline), the rest is for the answer (the analysis of what was
// found, the output); main's hard stop (answer_clock.hpp) is at S.
void add_time_limit_option(CLI::App* cmd, std::optional<std::string>& time_limit);
double parse_time_limit(const std::optional<std::string>& time_limit);
Deadline solve_deadline(const std::optional<std::string>& time_limit);
constexpr double kSolveShareOfTimeLimit = 0.9;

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
