// `ppcm`: the command-line tool of docs/cli.md.
// Exit status: 0 answered, 1 valid question without an acceptable answer,
// 2 bad input (one line on stderr naming the value).
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "answer_clock.hpp"
#include "arguments.hpp"
#include "batch.hpp"
#include "commands.hpp"
#include "experiment_command.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/core/model_json.hpp"
#include "ppcm/solvers/registry.hpp"

namespace {
// A message on one line: a control character from a value (a newline in an
// argument) is written escaped, so that exit 2 keeps its one line.
std::string one_line(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (static_cast<unsigned char>(c) >= 0x20 && c != 0x7f) {
      out += c;
      continue;
    }
    char buf[8];
    std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned char>(c));
    out += buf;
  }
  return out;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace ppcm::cli;
  CLI::App app{"ppcm: kinetostatics of the planar 3-PRFlex parallel continuum manipulator"};
  // Set before the subcommands are added: each inherits it (and puts its examples before it).
  app.footer(
      "Units: SI (m, rad, N, N m), angles counter-clockwise. Vectors are comma-separated, without spaces:\n"
      "  --inputs -0.04,0,0,0,0.04,0\n"
      "Exit status: 0 answered; 1 a valid question without an acceptable answer (no convergence,\n"
      "  unstable, unreachable or unattainable, time limit: the answer still comes, with its status and\n"
      "  message); 2 bad input (one line on stderr names the value).\n"
      "'ppcm SUBCOMMAND --help' lists its options; docs/cli.md and docs/model.md explain them.");
  app.set_version_flag("--version", "ppcm " PPCM_VERSION);
  app.require_subcommand(1);
  CommonOptions common;
  ForwardArgs fwd;
  InverseArgs inv;

  auto add_common = [&](CLI::App* sub) {
    sub->add_option("--model", common.model_file,
                    "model JSON file, as written by 'ppcm model' (default: the embedded model)")
        ->type_name("FILE");
    sub->add_option("--segments", common.segments, "segments per strip, 1 to 5000 (default: the model's, 20 embedded)")
        ->type_name("N");
    sub->add_flag("--axial-compliance", common.axial_compliance, "add the strips' axial compliance");
    sub->add_flag("--json", common.json, "print one JSON object (default: text for people)");
  };
  CLI::App* model_cmd = app.add_subcommand("model", "print the default model as JSON");
  add_common(model_cmd);
  model_cmd->footer("Examples:\n  ppcm model > my-model.json\n  ppcm model --model my-model.json --segments 40\n\n" +
                    model_cmd->get_footer());
  CLI::App* forward_cmd = app.add_subcommand("forward", "equilibrium for given inputs and load");
  add_common(forward_cmd);
  forward_cmd->add_option("--inputs", fwd.inputs, "q1,psi1,q2,psi2,q3,psi3 [m, rad]")
      ->required()
      ->type_name("Q1,PSI1,Q2,PSI2,Q3,PSI3");
  forward_cmd->add_option("--load", fwd.load,
                          "fx,fy,mz on the platform origin, world frame [N, N, N m] (default 0,0,0)")
      ->type_name("FX,FY,MZ");
  add_start_options(forward_cmd, fwd.start);
  add_time_limit_option(forward_cmd, fwd.time_limit);
  forward_cmd->add_flag("--cold", fwd.cold,
                        "time the process's first solve as it comes: no untimed warm-up on a 4-segment copy of "
                        "the model before it (see solve_time_s; there is none with --time-limit either)");
  forward_cmd->footer(
      "Examples:\n"
      "  ppcm forward --inputs -0.06,0.3,0,0.1,0.05,-0.2 --load 1,-2,0.05\n"
      "  ppcm forward --inputs -0.04,-0.3,0,0,0.04,0.3 --bending -1,1,1 --json\n"
      "  ppcm modes --inputs -0.04,-0.3,0,0,0.04,0.3 --json |\n"
      "      ppcm forward --inputs -0.04,-0.3,0,0,0.04,0.3 --guess -\n\n" +
      forward_cmd->get_footer());
  CLI::App* inverse_cmd = app.add_subcommand("inverse", "inputs for a given pose and load");
  add_common(inverse_cmd);
  add_inverse_options(inverse_cmd, inv);
  ModesArgs modes_args;
  CLI::App* modes_cmd = app.add_subcommand("modes", "every equilibrium found at given inputs and load (working modes)");
  add_common(modes_cmd);
  add_modes_options(modes_cmd, modes_args);
  PathArgs path_args;
  CLI::App* path_cmd =
      app.add_subcommand("path", "quasi-static path in inputs and/or load: points, folds, branch points, snaps");
  add_common(path_cmd);
  add_path_options(path_cmd, path_args);
  StiffnessRangeArgs range_args;
  CLI::App* range_cmd = app.add_subcommand(
      "stiffness-range", "least and greatest stiffness along x, y, phi (and --direction) over stable actuations at a pose");
  add_common(range_cmd);
  add_stiffness_range_options(range_cmd, range_args);
  const BatchCommand batch = add_batch_command(app, common);
  const ExperimentCommand experiment = add_experiment_command(app, common);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "ppcm: " << one_line(e.what()) << "\n";
    return 2;
  }

  // The hard stop of --time-limit (a bad value is the command's to refuse).
  AnswerClock clock;
  const std::optional<std::string>* time_limit = forward_cmd->parsed()   ? &fwd.time_limit
                                                 : inverse_cmd->parsed() ? &inv.time_limit
                                                 : modes_cmd->parsed()   ? &modes_args.time_limit
                                                 : path_cmd->parsed()    ? &path_args.time_limit
                                                 : range_cmd->parsed()   ? &range_args.time_limit
                                                                         : nullptr;
  try {
    if (time_limit) clock.arm(parse_time_limit(*time_limit), common.json);
  } catch (const UsageError&) {
  }

  // The answer is written whole, after the clock is claimed.
  std::ostringstream answer;
  int status = 2;
  try {
    const ppcm::Model model = load_model(common);
    if (model_cmd->parsed()) status = run_model(model, answer);
    if (forward_cmd->parsed()) status = run_forward(model, common, fwd, answer);
    if (inverse_cmd->parsed()) status = run_inverse(model, common, inv, answer);
    if (modes_cmd->parsed()) status = run_modes(model, common, modes_args, answer);
    if (path_cmd->parsed()) status = run_path(model, common, path_args, answer);
    if (range_cmd->parsed()) status = run_stiffness_range(model, common, range_args, answer);
    if (batch.cmd->parsed()) status = run_batch(model, common, batch, std::cout);
    if (experiment.cmd->parsed()) status = run_experiment_command(model, common, experiment, std::cout);
  } catch (const UsageError& e) {
    clock.claim();
    std::cerr << "ppcm: " << one_line(e.what()) << "\n";
    return 2;
  } catch (const ppcm::ModelError& e) {
    clock.claim();
    std::cerr << "ppcm: invalid model: " << one_line(e.what()) << "\n";
    return 2;
  } catch (const ppcm::InputError& e) {
    clock.claim();
    std::cerr << "ppcm: " << one_line(e.what()) << "\n";
    return 2;
  } catch (const std::exception& e) {
    // Still one JSON object with --json: a script reading stdout gets a status.
    clock.claim();
    std::cerr << "ppcm: internal error: " << one_line(e.what()) << "\n";
    if (common.json) std::cout << nlohmann::json{{"status", "internal_error"}, {"message", e.what()}}.dump() << "\n";
    return 1;
  }
  clock.claim();
  std::cout << answer.str();
  return status;
}
