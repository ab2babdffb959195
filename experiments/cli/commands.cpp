#include "commands.hpp"

#include <algorithm>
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
  cmd->add_option("--solver", a.solver, "forward backend: " + choices(forward_backend_names()))
      ->capture_default_str()
      ->type_name("NAME");
  cmd->add_option("--guess-pose", a.guess_pose,
                  "x,y,phi [m, m, rad]: the equilibrium at (or nearest to) this pose, instead of continuation")
      ->type_name("X,Y,PHI");
  cmd->add_option("--guess", a.guess_file,
                  "FILE (- for stdin): restart from the equilibrium in a JSON written by forward, inverse, modes "
                  "or path")
      ->type_name("FILE");
  cmd->add_option("--bending", a.bending, "s1,s2,s3 (each +1 or -1): the stable equilibrium with this bending")
      ->type_name("S1,S2,S3");
}

void add_time_limit_option(CLI::App* cmd, std::optional<std::string>& time_limit) {
  cmd->add_option("--time-limit", time_limit,
                  "S [s]: answer within S seconds; when it runs out: exit 1, status time_limit, with the best "
                  "point found so far if any (default: no limit)")
      ->type_name("S");
}

double parse_time_limit(const std::optional<std::string>& text) {
  if (!text) return 0.0;
  const double s = parse_number("--time-limit", *text);
  if (!(s > 0)) throw UsageError("--time-limit must be > 0 s (got '" + *text + "')");
  return s;
}

Deadline solve_deadline(const std::optional<std::string>& text) {
  return Deadline::in(kSolveShareOfTimeLimit * parse_time_limit(text));
}

namespace {

void check_solver(const std::string& solver, const char* flag = "--solver") {
  try {
    forward_backend(solver);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string(flag) + ": " + e.what());
  }
}

// The start equilibrium of forward and path: continuation from home, a
// guessed pose, a state read back, or a bending signature.
ForwardResult start_equilibrium(const Model& model, const Inputs& u, const Wrench& load, const StartArgs& a,
                                const Deadline& deadline) {
  check_solver(a.solver);
  if ((a.guess_pose ? 1 : 0) + (a.guess_file ? 1 : 0) > 1)
    throw UsageError("--guess-pose and --guess choose the start two ways: give one");
  ForwardSolveOptions opt;
  opt.solver = a.solver;
  opt.deadline = deadline;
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

// An untimed first pass through the solve's code, on a copy of the model
// with 4 segments. Without it a fresh process's first solve also pays for
// the process's first run of that code (page faults on code and heap, cold
// caches): 0.4-0.6 ms on the development machine, 4 times the solve itself
// at n = 20 (with ipopt 6 ms of 28), and not what solve_time_s measures.
// Its answer or error is dropped: the timed solve reports for itself. Not
// with --time-limit (the limit is the answer's) nor at 4 segments or fewer
// (the copy would be the model: a failing solve would run twice).
void warm_up(const Model& model, const Inputs& u, const Wrench& load, StartArgs start) {
  Model small = model;
  small.discretization.segments = 4;
  start.guess_file.reset();  // a state written for n segments does not fit the copy
  try {
    (void)start_equilibrium(small, u, load, start, Deadline{});
  } catch (const std::exception&) {
  }
}

}  // namespace

int run_forward(const Model& model, const CommonOptions& common, const ForwardArgs& a, std::ostream& out) {
  const Inputs u = parse_vector("--inputs", a.inputs, 6);
  check_inputs(model, u);
  const Wrench load = parse_load(a.load, "--load");
  const Deadline deadline = solve_deadline(a.time_limit);
  if (!a.solve && !a.cold && !a.time_limit && model.discretization.segments > 4) warm_up(model, u, load, a.start);
  const auto cold = [&] { return start_equilibrium(model, u, load, a.start, deadline); };
  const ForwardResult r = a.solve ? a.solve(u, load, deadline, cold) : cold();
  const auto j = forward_json(model, r);
  if (common.json) out << j.dump() << "\n";
  else out << forward_text(j);
  return r.report.converged() ? 0 : 1;
}

void add_modes_options(CLI::App* cmd, ModesArgs& a) {
  cmd->add_option("--inputs", a.inputs, "q1,psi1,q2,psi2,q3,psi3 [m, rad]")
      ->required()
      ->type_name("Q1,PSI1,Q2,PSI2,Q3,PSI3");
  cmd->add_option("--load", a.load, "fx,fy,mz on the platform origin, world frame [N, N, N m] (default 0,0,0)")
      ->type_name("FX,FY,MZ");
  cmd->add_option("--solver", a.solver,
                  "forward backend (deflation with newton, newton-dense): " + choices(forward_backend_names()))
      ->capture_default_str()
      ->type_name("NAME");
  add_time_limit_option(cmd, a.time_limit);
  cmd->footer("Examples:\n"
              "  ppcm modes --inputs -0.04,-0.3,0,0,0.04,0.3\n"
              "  ppcm modes --inputs -0.05,0.1,0,0,0.05,-0.1 --load 0.3,-6,0 --json\n\n" +
              cmd->get_footer());
}

int run_modes(const Model& model, const CommonOptions& common, const ModesArgs& a, std::ostream& out) {
  const Inputs u = parse_vector("--inputs", a.inputs, 6);
  check_inputs(model, u);
  const Wrench load = parse_load(a.load, "--load");
  check_solver(a.solver);
  ModesOptions opt;
  opt.solver = a.solver;
  opt.time_limit_s = kSolveShareOfTimeLimit * parse_time_limit(a.time_limit);
  const ModesResult r = find_modes(model, u, load, opt);
  const auto j = modes_json(model, r);
  out << (common.json ? j.dump() + "\n" : modes_text(j));
  return r.found() && !r.time_limit_reached ? 0 : 1;
}

void add_path_options(CLI::App* cmd, PathArgs& a) {
  cmd->add_option("--inputs", a.inputs, "q1,psi1,q2,psi2,q3,psi3: the inputs at t = 0 [m, rad]")
      ->required()
      ->type_name("U0");
  cmd->add_option("--load", a.load, "fx,fy,mz: the load at t = 0 [N, N, N m] (default 0,0,0)")->type_name("F0");
  cmd->add_option("--to-inputs", a.to_inputs, "q1,...,psi3: the inputs at t = 1 [m, rad] (default U0)")
      ->type_name("U1");
  cmd->add_option("--to-load", a.to_load, "fx,fy,mz: the load at t = 1 [N, N, N m] (default F0)")->type_name("F1");
  cmd->add_option("--steps", a.steps, "nominal steps of the continuation, 1 to 100000 (default 50)")->type_name("N");
  cmd->add_option("--snap-solver", a.snap_solver,
                  "forward backend of the energy descent at a fold (default " + default_snap_backend() +
                      "; newton is O(n), ipopt seconds at n = 1000): " + choices(forward_backend_names()))
      ->type_name("NAME");
  add_time_limit_option(cmd, a.time_limit);
  add_start_options(cmd, a.start);
  cmd->footer("Needs --to-inputs, --to-load or both; the inputs and load move on the straight segment from t = 0 "
              "to t = 1.\n"
              "Examples:\n"
              "  ppcm path --inputs -0.05,0.1,0,0,0.05,-0.1 --to-load 0.45,-9,0\n"
              "  ppcm path --inputs -0.04,0,0,0,0.04,0 --to-inputs -0.06,0.3,0,0.1,0.05,-0.2 --steps 100 --json\n\n" +
              cmd->get_footer());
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
  if (a.snap_solver) {
    check_solver(*a.snap_solver, "--snap-solver");
    opt.snap_solver = *a.snap_solver;
  }
  const Deadline deadline = solve_deadline(a.time_limit);
  const ForwardResult start = start_equilibrium(model, u0, f0, a.start, deadline);
  if (!deadline.none()) opt.time_limit_s = std::max(1e-3, deadline.remaining_s());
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
  cmd->add_option("--pose", a.pose, "x,y,phi of the platform [m, m, rad]")->required()->type_name("X,Y,PHI");
  cmd->add_option("--load", a.load, "fx,fy,mz on the platform origin, world frame [N, N, N m] (default 0,0,0)")
      ->type_name("FX,FY,MZ");
  cmd->add_option("--objective", a.objective, "what resolves the redundancy: " + choices(objective_names()))
      ->capture_default_str()
      ->type_name("NAME");
  cmd->add_option("--target-stiffness", a.target_stiffness,
                  "the 3 x 3 K = d(fx,fy,mz)/d(x,y,phi) by rows, symmetric [N/m, N/rad; N m/m, N m/rad] "
                  "(only with --objective target-stiffness)")
      ->type_name("K11,...,K33");
  cmd->add_option("--direction", a.direction,
                  "dx,dy,dphi [m, m, rad], not zero (only with --objective max-stiffness)")
      ->type_name("DX,DY,DPHI");
  cmd->add_option("--start-inputs", a.start_inputs,
                  "q1,psi1,q2,psi2,q3,psi3 [m, rad]: where the search starts, and the reference of nearest "
                  "(default: home)")
      ->type_name("Q1,...,PSI3");
  cmd->add_option("--solver", a.solver,
                  "inverse backend (default " + default_inverse_backend() + "): " + choices(inverse_backend_names()))
      ->type_name("NAME");
  cmd->add_option("--search", a.search,
                  "auto|local|global: global samples the whole redundancy at the pose and refines the best "
                  "(auto: global for the stiffness objectives)")
      ->capture_default_str()
      ->type_name("MODE");
  add_time_limit_option(cmd, a.time_limit);
  cmd->footer("Examples:\n"
              "  ppcm inverse --pose 0.01,0.24,0.05\n"
              "  ppcm inverse --pose 0.01,0.24,0.05 --solver newton --start-inputs -0.05,0,0,0,0.05,0\n"
              "  ppcm inverse --pose 0,0.2,0 --objective max-stiffness --direction 1,0,0 --json\n"
              "  ppcm inverse --pose 0,0.2,0 --objective target-stiffness\n"
              "      --target-stiffness 4320,995,47.7,995,5930,-32.8,47.7,-32.8,7.37\n\n" +
              cmd->get_footer());
}

int run_inverse(const Model& model, const CommonOptions& common, const InverseArgs& a, std::ostream& out) {
  const Pose pose = parse_vector("--pose", a.pose, 3);
  const Wrench load = a.load ? Wrench(parse_vector("--load", *a.load, 3)) : Wrench::Zero();
  InverseSolveOptions opt;
  opt.deadline = solve_deadline(a.time_limit);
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
  const InverseResult r = a.solve ? a.solve(pose, load, *objective, opt) : solve_inverse(model, pose, load, *objective, opt);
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
  cmd->add_option("--pose", a.pose, "x,y,phi of the platform [m, m, rad]")->required()->type_name("X,Y,PHI");
  cmd->add_option("--load", a.load, "fx,fy,mz on the platform origin, world frame [N, N, N m] (default 0,0,0)")
      ->type_name("FX,FY,MZ");
  cmd->add_option("--direction", a.direction,
                  "dx,dy,dphi [m, m, rad], not zero: a fourth direction besides x, y and phi")
      ->type_name("DX,DY,DPHI");
  cmd->add_flag("--samples", a.samples,
                "also list every stable sampled equilibrium (inputs, limb order, bending, stiffness)");
  add_time_limit_option(cmd, a.time_limit);
  cmd->footer("The stiffness along a unit direction d is 1 / (d^T C d): N/m along x or y, N m/rad about phi.\n"
              "Examples:\n"
              "  ppcm stiffness-range --pose 0,0.2,0\n"
              "  ppcm stiffness-range --pose 0,0.2,0 --direction 1,1,0 --samples --json\n\n" +
              cmd->get_footer());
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
  StiffnessRangeOptions opt;
  opt.deadline = solve_deadline(a.time_limit);
  const StiffnessRangeResult r = stiffness_range(model, pose, load, directions, opt);
  const auto j = stiffness_range_json(model, pose, load, r, a.samples);
  out << (common.json ? j.dump() + "\n" : stiffness_range_text(j));
  return r.report.converged() ? 0 : 1;
}

}  // namespace ppcm::cli
