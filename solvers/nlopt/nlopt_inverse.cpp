// `nlopt` for the redundant inverse problem (see nlopt_backends.hpp): the
// shared InverseProgram handed to NLOPT_LD_SLSQP in z = y ./ variable_scale,
// its end judged by finish_inverse_solve.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/QR>

#include "nlopt_handle.hpp"
#include "ppcm/problems/inverse_program.hpp"
#include "ppcm/solvers/nlopt/nlopt_backends.hpp"

namespace ppcm {
namespace {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr double kStepTolerance = 1e-10;  // xtol_abs: |dz| per variable
constexpr int kSlsqpRuns = 4;             // the first run and up to 3 restarts
constexpr int kProjections = 3;           // Gauss-Newton steps onto r = 0 after a run ...
constexpr double kProjectionReach = 1e3;  // ... if |r|_inf is below this times the tolerance

// NLopt's callbacks in z. Every evaluation is the program's (cached per
// point; it keeps the best feasible point): here only the count of
// objective evaluations, the history and stop_when_feasible.
struct SlsqpCallbacks {
  SlsqpCallbacks(InverseProgram& p, bool stop, nlopt_opt o) : program(p), stop_when_feasible(stop), opt(o) {}
  InverseProgram& program;
  const bool stop_when_feasible;
  const nlopt_opt opt;
  int evaluations = 0;
  bool stopped_feasible = false;
  Eigen::VectorXd y, y_prev, g, c;
  Eigen::MatrixXd J;
  std::vector<IterationRecord> history;

  void load(unsigned n, const double* z) {
    y = Eigen::Map<const Eigen::VectorXd>(z, n).cwiseProduct(program.variable_scale());
  }

  // A value it cannot give (a stiffness objective at a singular
  // configuration) is +inf to SLSQP: its line search then backtracks.
  static double objective(unsigned n, const double* z, double* grad, void* self) {
    auto& p = *static_cast<SlsqpCallbacks*>(self);
    ++p.evaluations;
    p.load(n, z);
    double f = HUGE_VAL;
    if ((grad && !p.program.cost_gradient(p.y, &p.g)) || !p.program.cost(p.y, &f)) return HUGE_VAL;
    if (grad) Eigen::Map<Eigen::VectorXd>(grad, n) = p.g.cwiseProduct(p.program.variable_scale());
    return f;
  }

  // Also one history record per objective evaluation (SLSQP asks for the
  // constraints right after it): |r|_inf there, |dy|_inf from the last one.
  static void constraints(unsigned m, double* c, unsigned n, const double* z, double* grad, void* self) {
    auto& p = *static_cast<SlsqpCallbacks*>(self);
    p.load(n, z);
    const bool ok = (!grad || p.program.constraint_jacobian(p.y, &p.J)) && p.program.constraints(p.y, &p.c);
    if (!ok) { p.c.setConstant(m, HUGE_VAL); p.J.setZero(m, n); }
    Eigen::Map<Eigen::VectorXd>(c, m) = p.c;
    if (grad) Eigen::Map<RowMajorMatrix>(grad, m, n) = p.J * p.program.variable_scale().asDiagonal();
    IterationRecord rec;
    rec.iteration = p.evaluations;
    rec.residual_inf = ok ? p.program.residual_inf(p.y) : HUGE_VAL;
    rec.step_inf = p.history.empty() ? 0.0 : (p.y - p.y_prev).lpNorm<Eigen::Infinity>();
    p.y_prev = p.y;
    p.history.push_back(rec);
    if (p.stop_when_feasible && rec.residual_inf <= p.program.tolerance() && p.program.within_bounds(p.y)) {
      p.stopped_feasible = true;
      nlopt_force_stop(p.opt);
    }
  }
};

// SLSQP's last point missing feasibility by a little: up to kProjections
// minimum-norm Gauss-Newton steps in z onto r = 0 (they move z by O(|r|)).
void project_onto_constraints(InverseProgram& program, const Eigen::VectorXd& lower_z,
                              const Eigen::VectorXd& upper_z, Eigen::VectorXd* z) {
  const Eigen::VectorXd& s = program.variable_scale();
  Eigen::VectorXd c;
  Eigen::MatrixXd J;
  for (int k = 0; k < kProjections; ++k) {
    const Eigen::VectorXd y = z->cwiseProduct(s);
    if (!program.constraint_jacobian(y, &J) || !program.constraints(y, &c)) return;
    const double r = program.residual_inf(y);
    if (!(r > program.tolerance() && r < kProjectionReach * program.tolerance())) return;
    *z -= (J * s.asDiagonal()).completeOrthogonalDecomposition().solve(c);
    *z = z->cwiseMax(lower_z).cwiseMin(upper_z);
  }
}

class NloptInverse final : public InverseBackend {
 public:
  explicit NloptInverse(const InverseBackendOptions& options) : InverseBackend(options) {}
  std::string name() const override { return "nlopt"; }

 protected:
  SolveReport run(const InverseEquilibrium& problem, const InverseObjective& objective, Eigen::VectorXd* y,
                  SolveGuard& guard) override {
    InverseProgram program(problem, objective, options_.constraint_tolerance);
    const int n = program.num_variables(), m = program.num_constraints();
    const Eigen::VectorXd& s = program.variable_scale();
    const Eigen::VectorXd lower_z = program.lower().cwiseQuotient(s), upper_z = program.upper().cwiseQuotient(s);
    // NLopt refuses a start outside the bounds: the inputs are clamped into
    // the limits (SLSQP then restores the equilibrium from there). That
    // start is the first best-point candidate and the stationarity scale.
    Eigen::VectorXd z = y->cwiseQuotient(s).cwiseMax(lower_z).cwiseMin(upper_z), g, c;
    const Eigen::VectorXd y0 = z.cwiseProduct(s);
    if (!program.cost_gradient(y0, &g))
      return guard.finish(SolveStatus::kNumericalFailure,
                          "the objective '" + objective.name() + "' cannot be evaluated at the start");
    program.constraints(y0, &c);
    program.set_start(y0);

    nlopt_detail::OptHandle handle(nlopt_create(NLOPT_LD_SLSQP, static_cast<unsigned>(n)));
    nlopt_opt opt = handle.get();
    if (!opt) return guard.finish(SolveStatus::kNumericalFailure, "NLopt could not create the optimiser");
    SlsqpCallbacks cb(program, options_.stop_when_feasible, opt);
    cb.history.reserve(options_.max_iterations);
    // NLopt's feasibility is ours: the constraint tolerance on every row.
    const Eigen::VectorXd row_tol = Eigen::VectorXd::Constant(m, options_.constraint_tolerance);
    const Eigen::VectorXd step_tol = Eigen::VectorXd::Constant(n, kStepTolerance);
    nlopt_result setup = nlopt_set_min_objective(opt, &SlsqpCallbacks::objective, &cb);
    if (setup > 0) setup = nlopt_add_equality_mconstraint(opt, m, &SlsqpCallbacks::constraints, &cb, row_tol.data());
    if (setup > 0) setup = nlopt_set_lower_bounds(opt, lower_z.data());
    if (setup > 0) setup = nlopt_set_upper_bounds(opt, upper_z.data());
    if (setup > 0) setup = nlopt_set_xtol_abs(opt, step_tol.data());
    if (setup <= 0) return guard.finish(SolveStatus::kInvalidOptions, nlopt_detail::refused_setup_message(opt, setup));

    // SLSQP can end on its step test (XTOL_REACHED) short of stationarity:
    // its line search shrinks the step to nothing when the quasi-Newton
    // Hessian has gone bad. A restart from that point (identity Hessian
    // again) continues, within the one evaluation budget of the solve.
    nlopt_result result = NLOPT_FAILURE;
    int runs = 0;
    for (bool restart = true; restart;) {
      ++runs;
      nlopt_set_maxeval(opt, options_.max_iterations - cb.evaluations);
      if (!options_.deadline.none()) nlopt_set_maxtime(opt, std::max(1e-3, options_.deadline.remaining_s()));
      double f_min = 0.0;
      result = nlopt_optimize(opt, z.data(), &f_min);
      project_onto_constraints(program, lower_z, upper_z, &z);
      restart = !cb.stopped_feasible && nlopt_detail::ended_by_own_tests(result) && runs < kSlsqpRuns &&
                cb.evaluations < options_.max_iterations;
      if (restart) {
        const InverseVerdict verdict = program.judge(z.cwiseProduct(s));
        restart = verdict.evaluated && !verdict.stationary;
      }
    }
    const int evaluations = guard.report().iterations = cb.evaluations;
    guard.report().history = std::move(cb.history);

    InverseRunEnd end;
    end.has_point = true;
    end.point = z.cwiseProduct(s);
    end.own_test_passed = nlopt_detail::ended_by_own_tests(result);
    end.failure = result == NLOPT_MAXEVAL_REACHED ? SolveStatus::kIterationLimit : SolveStatus::kNumericalFailure;
    end.stopped_feasible = cb.stopped_feasible;
    std::ostringstream how;
    how << "SLSQP ended with " << nlopt_result_to_string(result) << " after " << evaluations
        << " objective evaluation" << (evaluations == 1 ? "" : "s");
    if (runs > 1) how << " (" << runs - 1 << " restart" << (runs > 2 ? "s" : "") << ")";
    if (end.failure == SolveStatus::kNumericalFailure && !end.own_test_passed)
      if (const char* err = nlopt_get_errmsg(opt)) how << " (" << err << ")";
    end.how = how.str();
    return finish_inverse_solve(program, end, guard, y);
  }
};

}  // namespace

std::unique_ptr<InverseBackend> make_nlopt_inverse_backend(const InverseBackendOptions& options) {
  return std::make_unique<NloptInverse>(options);
}

}  // namespace ppcm
