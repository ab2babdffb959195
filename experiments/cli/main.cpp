// `ppcm`: the command-line tool of INTERFACE.md.
// Exit status: 0 answered, 1 valid question without an acceptable answer,
// 2 bad input (one line on stderr naming the value).
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "arguments.hpp"
#include "commands.hpp"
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
  app.set_version_flag("--version", "ppcm " PPCM_VERSION);
  app.require_subcommand(1);
  CommonOptions common;
  ForwardArgs fwd;
  InverseArgs inv;

  auto add_common = [&](CLI::App* sub) {
    sub->add_option("--model", common.model_file, "model JSON file (default: the embedded model)");
    sub->add_option("--segments", common.segments, "segments per strip, 1 to 5000");
    sub->add_flag("--axial-compliance", common.axial_compliance, "add the strips' axial compliance");
    sub->add_flag("--json", common.json, "print one JSON object");
  };
  CLI::App* model_cmd = app.add_subcommand("model", "print the default model as JSON");
  add_common(model_cmd);
  CLI::App* forward_cmd = app.add_subcommand("forward", "equilibrium for given inputs and load");
  add_common(forward_cmd);
  forward_cmd->add_option("--inputs", fwd.inputs, "q1,psi1,q2,psi2,q3,psi3 [m, rad]")->required();
  forward_cmd->add_option("--load", fwd.load, "fx,fy,mz on the platform origin [N, N m]");
  add_start_options(forward_cmd, fwd.start);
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

  try {
    const ppcm::Model model = load_model(common);
    if (model_cmd->parsed()) return run_model(model, std::cout);
    if (forward_cmd->parsed()) return run_forward(model, common, fwd, std::cout);
    if (inverse_cmd->parsed()) return run_inverse(model, common, inv, std::cout);
    if (modes_cmd->parsed()) return run_modes(model, common, modes_args, std::cout);
    if (path_cmd->parsed()) return run_path(model, common, path_args, std::cout);
    if (range_cmd->parsed()) return run_stiffness_range(model, common, range_args, std::cout);
  } catch (const UsageError& e) {
    std::cerr << "ppcm: " << one_line(e.what()) << "\n";
    return 2;
  } catch (const ppcm::ModelError& e) {
    std::cerr << "ppcm: invalid model: " << one_line(e.what()) << "\n";
    return 2;
  } catch (const ppcm::InputError& e) {
    std::cerr << "ppcm: " << one_line(e.what()) << "\n";
    return 2;
  } catch (const std::exception& e) {
    // Still one JSON object with --json: a script reading stdout gets a status.
    std::cerr << "ppcm: internal error: " << one_line(e.what()) << "\n";
    if (common.json) std::cout << nlohmann::json{{"status", "internal_error"}, {"message", e.what()}}.dump() << "\n";
    return 1;
  }
  return 2;
}
