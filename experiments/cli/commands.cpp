#include "commands.hpp"

#include <CLI/CLI.hpp>
#include <Eigen/Eigenvalues>

#include "arguments.hpp"
#include "forward_output.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/core/model_json.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/problems/inverse_objectives.hpp"
#include "inverse_output.hpp"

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

int run_inverse(const Model& model, const CommonOptions& common, const InverseArgs& a, std::ostream& out) {
  const Pose pose = parse_vector("--pose", a.pose, 3);
  const Wrench load = a.load ? Wrench(parse_vector("--load", *a.load, 3)) : Wrench::Zero();
  InverseSolveOptions opt;
  if (a.start_inputs) {
    opt.start_inputs = Inputs(parse_vector("--start-inputs", *a.start_inputs, 6));
    check_inputs(model, *opt.start_inputs);
  }
  const double length = characteristic_length(model);
  std::unique_ptr<InverseObjective> objective;
  if (a.objective == "nearest") {
    objective = make_nearest_objective(opt.start_inputs ? *opt.start_inputs : straight_configuration(model).inputs, length);
  } else if (a.objective == "min-energy") {
    objective = make_min_energy_objective();
  } else if (a.objective == "target-stiffness") {
    if (!a.target_stiffness) throw UsageError("--objective target-stiffness needs --target-stiffness k11,...,k33");
    const Eigen::VectorXd k = parse_vector("--target-stiffness", *a.target_stiffness, 9);
    const Eigen::Matrix3d K = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(k.data());
    if ((K - K.transpose()).norm() > 1e-9 * K.norm())
      throw UsageError("--target-stiffness must be symmetric (a stiffness is); got '" + *a.target_stiffness + "'");
    if (Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(K).eigenvalues().minCoeff() <= 0)
      throw UsageError("--target-stiffness must be positive definite (a stable stiffness is); got '" +
                       *a.target_stiffness + "'");
    objective = make_target_stiffness_objective(K);
  } else if (a.objective == "max-stiffness") {
    if (!a.direction) throw UsageError("--objective max-stiffness needs --direction dx,dy,dphi");
    const Eigen::Vector3d d = parse_vector("--direction", *a.direction, 3);
    if (d.norm() == 0) throw UsageError("--direction must not be zero (got '" + *a.direction + "')");
    objective = make_max_stiffness_objective(d, length);
  } else {
    throw UsageError("--objective: unknown objective '" + a.objective +
                     "' (known: nearest, min-energy, target-stiffness, max-stiffness)");
  }
  if (a.direction && a.objective != "max-stiffness") throw UsageError("--direction goes with --objective max-stiffness");
  if (a.target_stiffness && a.objective != "target-stiffness")
    throw UsageError("--target-stiffness goes with --objective target-stiffness");
  if (!a.solver.empty()) {
    const auto names = inverse_backend_names();
    if (std::find(names.begin(), names.end(), a.solver) == names.end()) {
      std::string known;
      for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
      throw UsageError("--solver: unknown inverse solver '" + a.solver + "' (known: " + known + ")");
    }
    if (!make_inverse_backend(a.solver)->supports(*objective))
      throw UsageError("--solver " + a.solver + " does not solve the objective '" + a.objective + "'");
  }
  opt.solver = a.solver;
  const InverseResult r = solve_inverse(model, pose, load, *objective, opt);
  out << (common.json ? inverse_json(model, load, *objective, r).dump() + "\n"
                      : inverse_text(inverse_json(model, load, *objective, r)));
  return r.report.converged() ? 0 : 1;
}

}  // namespace ppcm::cli
