#include "commands.hpp"

#include <sstream>

#include <CLI/CLI.hpp>
#include <Eigen/Eigenvalues>

#include "arguments.hpp"
#include "forward_output.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/core/model_json.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/registry.hpp"
#include "ppcm/problems/inverse_objectives.hpp"
#include "guess_file.hpp"
#include "inverse_output.hpp"
#include "modes_path_output.hpp"
#include "stiffness_range_output.hpp"
#include "ppcm/solvers/stiffness_range.hpp"
#include "ppcm/solvers/modes.hpp"
#include "ppcm/solvers/path.hpp"

namespace ppcm::cli {

std::string choices(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : "|") + n;
  return out;
}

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

void add_start_options(CLI::App* cmd, StartArgs& a) {
  cmd->add_option("--solver", a.solver, "forward backend: " + choices(forward_backend_names()))->capture_default_str();
  cmd->add_option("--guess-pose", a.guess_pose,
                  "x,y,phi [m, rad]: the equilibrium at (or nearest to) this pose, instead of continuation");
  cmd->add_option("--guess", a.guess_file,
                  "FILE (- for stdin): restart from the equilibrium in a JSON written by forward, modes or path");
  cmd->add_option("--bending", a.bending, "s1,s2,s3 (each +1 or -1): the stable equilibrium with this bending");
}

namespace {

void check_solver(const std::string& solver) {
  try {
    forward_backend(solver);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--solver: ") + e.what());
  }
}

// The start equilibrium of forward and path: continuation from home, a
// guessed pose, a state read back, or a bending signature.
ForwardResult start_equilibrium(const Model& model, const Inputs& u, const Wrench& load, const StartArgs& a) {
  check_solver(a.solver);
  if ((a.guess_pose ? 1 : 0) + (a.guess_file ? 1 : 0) > 1)
    throw UsageError("--guess-pose and --guess choose the start two ways: give one");
  ForwardSolveOptions opt;
  opt.solver = a.solver;
  if (a.guess_pose) opt.guess_pose = Pose(parse_vector("--guess-pose", *a.guess_pose, 3));
  if (a.guess_file) opt.guess_state = read_guess_state(*a.guess_file, model);
  const auto manipulator = make_manipulator(model);
  if (a.bending) {
    const Eigen::VectorXd b = parse_vector("--bending", *a.bending, 3);
    std::array<int, 3> signs{};
    for (int k = 0; k < 3; ++k) {
      if (b(k) != 1 && b(k) != -1) throw UsageError("--bending takes +1 or -1 per strip (got '" + *a.bending + "')");
      signs[k] = static_cast<int>(b(k));
    }
    return solve_forward_with_bending(manipulator, u, load, signs, opt);
  }
  return solve_forward(manipulator, u, load, opt);
}

Wrench parse_load(const std::optional<std::string>& text, const char* option) {
  return text ? Wrench(parse_vector(option, *text, 3)) : Wrench::Zero();
}

}  // namespace

int run_forward(const Model& model, const CommonOptions& common, const ForwardArgs& a, std::ostream& out) {
  const Inputs u = parse_vector("--inputs", a.inputs, 6);
  check_inputs(model, u);
  const Wrench load = parse_load(a.load, "--load");
  const ForwardResult r = start_equilibrium(model, u, load, a.start);
  const auto j = forward_json(model, r);
  if (common.json) out << j.dump() << "\n";
  else out << forward_text(j);
  return r.report.converged() ? 0 : 1;
}

void add_modes_options(CLI::App* cmd, ModesArgs& a) {
  cmd->add_option("--inputs", a.inputs, "q1,psi1,q2,psi2,q3,psi3 [m, rad]")->required();
  cmd->add_option("--load", a.load, "fx,fy,mz on the platform origin [N, N m]");
  cmd->add_option("--solver", a.solver,
                  "forward backend (deflation with newton, newton-dense): " + choices(forward_backend_names()))
      ->capture_default_str();
  cmd->add_option("--time-limit", a.time_limit, "S [s]: stop starting new solves after S, return what was found");
}

namespace {
// --time-limit S: a positive, finite number of seconds.
double parse_time_limit(const std::optional<std::string>& text) {
  if (!text) return 0.0;
  const double s = parse_number("--time-limit", *text);
  if (!(s > 0)) throw UsageError("--time-limit must be > 0 s (got '" + *text + "')");
  return s;
}
}  // namespace

int run_modes(const Model& model, const CommonOptions& common, const ModesArgs& a, std::ostream& out) {
  const Inputs u = parse_vector("--inputs", a.inputs, 6);
  check_inputs(model, u);
  const Wrench load = parse_load(a.load, "--load");
  check_solver(a.solver);
  ModesOptions opt;
  opt.solver = a.solver;
  opt.time_limit_s = parse_time_limit(a.time_limit);
  const ModesResult r = find_modes(model, u, load, opt);
  const auto j = modes_json(model, r);
  out << (common.json ? j.dump() + "\n" : modes_text(j));
  return r.found() && !r.time_limit_reached ? 0 : 1;
}

void add_path_options(CLI::App* cmd, PathArgs& a) {
  cmd->add_option("--inputs", a.inputs, "U0 = q1,psi1,...: the inputs at t = 0 [m, rad]")->required();
  cmd->add_option("--load", a.load, "F0 = fx,fy,mz at t = 0 [N, N m]");
  cmd->add_option("--to-inputs", a.to_inputs, "U1: the inputs at t = 1 (default U0)");
  cmd->add_option("--to-load", a.to_load, "F1: the load at t = 1 (default F0)");
  cmd->add_option("--steps", a.steps, "nominal steps of the continuation (default 50)");
  cmd->add_option("--time-limit", a.time_limit, "S [s]: end the path after S (exit 1, a limit event)");
  add_start_options(cmd, a.start);
}

int run_path(const Model& model, const CommonOptions& common, const PathArgs& a, std::ostream& out) {
  const Inputs u0 = parse_vector("--inputs", a.inputs, 6);
  check_inputs(model, u0);
  const Wrench f0 = parse_load(a.load, "--load");
  if (!a.to_inputs && !a.to_load) throw UsageError("path needs --to-inputs, --to-load or both");
  const Inputs u1 = a.to_inputs ? Inputs(parse_vector("--to-inputs", *a.to_inputs, 6)) : u0;
  check_inputs(model, u1);  // the limits are a box: u0 and u1 within them hold the whole segment
  const Wrench f1 = a.to_load ? Wrench(parse_vector("--to-load", *a.to_load, 3)) : f0;
  PathOptions opt;
  if (a.steps) opt.steps = parse_int("--steps", *a.steps, 1, 100000);
  opt.time_limit_s = parse_time_limit(a.time_limit);
  const ForwardResult start = start_equilibrium(model, u0, f0, a.start);
  if (!start.report.converged()) {
    nlohmann::ordered_json j;
    j["status"] = to_string(start.report.status);
    j["message"] = "no stable start equilibrium at t = 0: " + start.report.message;
    j["points"] = nlohmann::ordered_json::array();
    j["events"] = nlohmann::ordered_json::array();
    j["end"] = forward_json(model, ForwardResult{});
    out << (common.json ? j.dump() + "\n" : j["status"].get<std::string>() + ": " + j["message"].get<std::string>() + "\n");
    return 1;
  }
  const PathResult r = follow_path(make_manipulator(model), start, u1, f1, opt);
  const auto j = path_json(model, r);
  out << (common.json ? j.dump() + "\n" : path_text(j));
  return r.converged() ? 0 : 1;
}

void add_inverse_options(CLI::App* cmd, InverseArgs& a) {
  cmd->add_option("--pose", a.pose, "x,y,phi [m, rad]")->required();
  cmd->add_option("--load", a.load, "fx,fy,mz [N, N m]");
  cmd->add_option("--objective", a.objective, "what resolves the redundancy: " + choices(objective_names()))
      ->capture_default_str();
  cmd->add_option("--target-stiffness", a.target_stiffness, "k11,...,k33 (rows)");
  cmd->add_option("--direction", a.direction, "dx,dy,dphi");
  cmd->add_option("--start-inputs", a.start_inputs, "q1,psi1,...,psi3");
  cmd->add_option("--solver", a.solver, "inverse backend (default ipopt): " + choices(inverse_backend_names()));
  cmd->add_option("--search", a.search,
                  "auto|local|global: global samples the whole redundancy at the pose and refines the best "
                  "(auto: global for the stiffness objectives)")
      ->capture_default_str();
}

int run_inverse(const Model& model, const CommonOptions& common, const InverseArgs& a, std::ostream& out) {
  const Pose pose = parse_vector("--pose", a.pose, 3);
  const Wrench load = a.load ? Wrench(parse_vector("--load", *a.load, 3)) : Wrench::Zero();
  InverseSolveOptions opt;
  if (a.start_inputs) {
    opt.start_inputs = Inputs(parse_vector("--start-inputs", *a.start_inputs, 6));
    check_inputs(model, *opt.start_inputs);
  }
  // The objective from the registry of objectives (make_objective); the
  // flags are named here, the values are checked there.
  ObjectiveArguments args;
  args.reference = opt.start_inputs ? *opt.start_inputs : straight_configuration(model).inputs;
  if (a.objective == "target-stiffness" && !a.target_stiffness)
    throw UsageError("--objective target-stiffness needs --target-stiffness k11,...,k33");
  if (a.objective == "max-stiffness" && !a.direction)
    throw UsageError("--objective max-stiffness needs --direction dx,dy,dphi");
  // A measured or finite-difference stiffness is symmetric only to its own
  // accuracy: within 1e-3 (relative, Frobenius) it is symmetrised, and the
  // JSON says so; beyond, it is refused with the size of the asymmetry.
  double asymmetry = 0.0;
  if (a.target_stiffness) {
    const Eigen::VectorXd k = parse_vector("--target-stiffness", *a.target_stiffness, 9);
    const Eigen::Matrix3d K = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(k.data());
    asymmetry = K.norm() > 0 ? (K - K.transpose()).norm() / K.norm() : 0.0;
    if (asymmetry > 1e-3) {
      std::ostringstream os;
      os << "--target-stiffness must be symmetric (a stiffness is) to 1e-3 relative; '" << *a.target_stiffness
         << "' has a relative asymmetry " << asymmetry;
      throw UsageError(os.str());
    }
    args.target = 0.5 * (K + K.transpose());
  }
  if (a.direction) args.direction = Eigen::Vector3d(parse_vector("--direction", *a.direction, 3));
  std::unique_ptr<InverseObjective> objective;
  try {
    objective = make_objective(a.objective, model, args);
  } catch (const std::invalid_argument& e) {
    std::string given;
    if (a.target_stiffness) given += " (--target-stiffness '" + *a.target_stiffness + "')";
    if (a.direction) given += " (--direction '" + *a.direction + "')";
    throw UsageError("--objective " + a.objective + ": " + e.what() + given);
  }
  if (!a.solver.empty()) {
    try {
      if (!inverse_backend(a.solver).supports(*objective))
        throw UsageError("--solver " + a.solver + " does not solve the objective '" + a.objective + "'");
    } catch (const UsageError&) {
      throw;
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--solver: ") + e.what());
    }
  }
  opt.solver = a.solver;
  if (a.search == "auto") opt.search = InverseSearch::kAuto;
  else if (a.search == "local") opt.search = InverseSearch::kLocal;
  else if (a.search == "global") opt.search = InverseSearch::kGlobal;
  else throw UsageError("--search takes auto, local or global (got '" + a.search + "')");
  const InverseResult r = solve_inverse(model, pose, load, *objective, opt);
  auto j = inverse_json(model, load, *objective, r);
  if (a.target_stiffness) {
    j["target_symmetrized"] = asymmetry > 0;
    // How far the stiffness reached is from the target, per principal
    // direction: the nearest attainable one when the target is not met.
    const ForwardResult& e = r.equilibrium;
    if (e.has_equilibrium() && e.analysis.stiffness) {
      const StiffnessMismatch m = stiffness_mismatch(*e.analysis.stiffness, *args.target);
      nlohmann::ordered_json dirs = nlohmann::ordered_json::array();
      for (int k = 0; k < 3; ++k) dirs.push_back({m.directions(0, k), m.directions(1, k), m.directions(2, k)});
      j["target_relative_errors"] = {m.relative_errors(0), m.relative_errors(1), m.relative_errors(2)};
      j["target_principal_directions"] = dirs;
    } else {
      j["target_relative_errors"] = nullptr;
      j["target_principal_directions"] = nullptr;
    }
  }
  out << (common.json ? j.dump() + "\n" : inverse_text(j));
  return r.report.converged() ? 0 : 1;
}

}  // namespace ppcm::cli

namespace ppcm::cli {

void add_stiffness_range_options(CLI::App* cmd, StiffnessRangeArgs& a) {
  cmd->add_option("--pose", a.pose, "x,y,phi [m, rad]")->required();
  cmd->add_option("--load", a.load, "fx,fy,mz [N, N m]");
  cmd->add_option("--direction", a.direction, "dx,dy,dphi: a fourth direction besides x, y and phi");
  cmd->add_flag("--samples", a.samples,
                "also list every stable sampled equilibrium (inputs, limb order, bending, stiffness)");
}

int run_stiffness_range(const Model& model, const CommonOptions& common, const StiffnessRangeArgs& a,
                        std::ostream& out) {
  const Pose pose = parse_vector("--pose", a.pose, 3);
  const Wrench load = parse_load(a.load, "--load");
  std::vector<Eigen::Vector3d> directions = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                             Eigen::Vector3d::UnitZ()};
  if (a.direction) {
    const Eigen::Vector3d d = parse_vector("--direction", *a.direction, 3);
    if (d.norm() == 0) throw UsageError("--direction must not be zero (got '" + *a.direction + "')");
    directions.push_back(d);
  }
  const StiffnessRangeResult r = stiffness_range(model, pose, load, directions);
  const auto j = stiffness_range_json(model, pose, load, r, a.samples);
  out << (common.json ? j.dump() + "\n" : stiffness_range_text(j));
  return r.report.converged() ? 0 : 1;
}

}  // namespace ppcm::cli
