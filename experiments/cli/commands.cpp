#include "commands.hpp"

#include <CLI/CLI.hpp>

#include "arguments.hpp"
#include "forward_output.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/core/model_json.hpp"
#include "ppcm/solvers/forward_solve.hpp"

namespace ppcm::cli {

Model load_model(const CommonOptions& c) {
  Model m = c.model_file.empty() ? default_model() : load_model_file(c.model_file);
  if (c.segments) m.discretization.segments = parse_int("--segments", *c.segments, 1, 5000);
  if (c.axial_compliance) m.discretization.axial_compliance = true;
  return m;
}

int run_model(const Model& model, std::ostream& out) {
  out << model_to_json(model).dump(2) << "\n";
  return 0;
}

int run_forward(const Model& model, const CommonOptions& common, const ForwardArgs& a, std::ostream& out) {
  const Inputs u = parse_vector("--inputs", a.inputs, 6);
  check_inputs(model, u);
  const Wrench load = a.load ? Wrench(parse_vector("--load", *a.load, 3)) : Wrench::Zero();
  ForwardSolveOptions opt;
  opt.solver = a.solver;
  if (a.guess_pose) opt.guess_pose = Pose(parse_vector("--guess-pose", *a.guess_pose, 3));
  {
    const auto names = forward_backend_names();
    if (std::find(names.begin(), names.end(), a.solver) == names.end()) {
      std::string known;
      for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
      throw UsageError("--solver: unknown solver '" + a.solver + "' (known: " + known + ")");
    }
  }
  const ForwardResult r = solve_forward(model, u, load, opt);
  const ForwardEquilibrium problem(model, u, load);
  const auto j = forward_json(problem, r);
  if (common.json) out << j.dump() << "\n";
  else out << forward_text(j);
  return r.report.converged() ? 0 : 1;
}

void add_inverse_options(CLI::App* cmd, InverseArgs& a) {
  cmd->add_option("--pose", a.pose, "x,y,phi [m, rad]")->required();
  cmd->add_option("--load", a.load, "fx,fy,mz [N, N m]");
  cmd->add_option("--objective", a.objective, "nearest|min-energy|target-stiffness|max-stiffness");
  cmd->add_option("--target-stiffness", a.target_stiffness, "k11,...,k33 (rows)");
  cmd->add_option("--direction", a.direction, "dx,dy,dphi");
  cmd->add_option("--start-inputs", a.start_inputs, "q1,psi1,...,psi3");
  cmd->add_option("--solver", a.solver, "backend");
}

int run_inverse(const Model&, const CommonOptions&, const InverseArgs&, std::ostream&) {
  throw UsageError("inverse: not available yet in this build");
}

}  // namespace ppcm::cli
