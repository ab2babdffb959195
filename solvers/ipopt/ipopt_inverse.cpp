// `ipopt` for the redundant inverse problem (see ipopt_backends.hpp): the shared InverseProgram as an Ipopt TNLP
// (evaluations, caches, sparsity, best feasible point: the program's), its end judged by finish_inverse_solve.
#include <string>
#include <utility>
#include <vector>

#include <IpIpoptCalculatedQuantities.hpp>

#include "ipopt_common.hpp"
#include "ppcm/problems/inverse_program.hpp"
#include "ppcm/solvers/ipopt/ipopt_backends.hpp"

namespace ppcm {
namespace {

using Ipopt::Index;
using Ipopt::Number;
using Vec = Eigen::Map<Eigen::VectorXd>;

// Ipopt's unknowns: q in l, psi in rad, passive joints in 0.1 rad, forces in N, moments in N l (its rows: the
// program's row_scale). Not the program's variable_scale (0.76 rad, 10.5 N, 1.3 N m at n = 20): with it the
// target-stiffness benchmark (n = 20) took 27 iterations, 21.2 ms, against 14 and 13.1 ms (the other objectives
// 8-10 against 9-11), and over 18 poses target-stiffness 14 % more iterations (24 vs 12 at (0, 0.23, 0)).
Eigen::VectorXd unknown_magnitudes(const InverseProgram& program) {
  const InverseLayout& L = program.problem().layout();
  const double l = characteristic_length(program.problem().model());
  Eigen::VectorXd s(L.size());
  for (int j = 0; j < kNumLimbs; ++j) {
    s.segment<2>(L.inputs() + 2 * j) << l, 1.0;
    s.segment(L.theta(j), L.np).setConstant(0.1);
    s.segment<3>(L.wrench(j)) << 1.0, 1.0, l;
  }
  return s;
}

class InverseTnlp final : public Ipopt::TNLP {
 public:
  InverseTnlp(InverseProgram& p, const Eigen::VectorXd& y0, const Eigen::VectorXd& unknown, double f_scale, bool stop,
              const Deadline& deadline)
      : p_(p), y0_(y0), unknown_(unknown), f_scale_(f_scale), stop_when_feasible_(stop), deadline_(deadline) {}
  Eigen::VectorXd solution;  // Ipopt's final point, if it returned one
  std::vector<IterationRecord> history;
  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac, Index& nnz_h, IndexStyleEnum& style) override {
    n = p_.num_variables(), m = p_.num_constraints(), nnz_jac = static_cast<Index>(p_.jacobian_structure().size());
    nnz_h = 0, style = C_STYLE;  // limited-memory quasi-Newton: no Hessian asked for
    return true;
  }
  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) override {
    Vec(x_l, n) = p_.lower().cwiseMax(-ipopt_detail::kNoBound);
    Vec(x_u, n) = p_.upper().cwiseMin(ipopt_detail::kNoBound);
    Vec(g_l, m).setZero(), Vec(g_u, m).setZero();
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool, Number*, Number*, Index, bool, Number*) override {
    if (init_x) Vec(x, n) = y0_;
    return true;
  }
  bool get_scaling_parameters(Number& obj_scaling, bool& use_x_scaling, Index n, Number* x_scaling,
                              bool& use_g_scaling, Index m, Number* g_scaling) override {
    obj_scaling = f_scale_, use_x_scaling = use_g_scaling = true;
    Vec(x_scaling, n) = unknown_.cwiseInverse();
    Vec(g_scaling, m) = p_.row_scale().cwiseInverse();
    return true;
  }
  // f alone in the line search; its gradient (one KKT solve more for a stiffness objective) at accepted points.
  bool eval_f(Index n, const Number* x, bool, Number& f) override { return p_.cost(load(n, x), &f); }
  bool eval_grad_f(Index n, const Number* x, bool, Number* grad) override {
    return p_.cost_gradient(load(n, x), &v_) && (Vec(grad, n) = v_, true);
  }
  bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
    return p_.constraints(load(n, x), &v_) && (Vec(g, m) = v_, true);
  }
  bool eval_jac_g(Index n, const Number* x, bool, Index, Index nnz, Index* rows, Index* cols, Number* values) override {
    const auto& s = p_.jacobian_structure();
    if (values && !p_.constraint_jacobian(load(n, x), &J_)) return false;
    for (Index k = 0; k < nnz; ++k)
      if (values) values[k] = J_(s[k].first, s[k].second);
      else rows[k] = s[k].first, cols[k] = s[k].second;
    return true;
  }
  bool eval_h(Index, const Number*, bool, Number, Index, const Number*, bool, Index, Index*, Index*, Number*) override {
    return false;  // never called: hessian_approximation is limited-memory
  }
  // A record per iteration after the start: the iterate's unscaled |r|_inf (3.11's inf_pr is the scaled
  // problem's; in restoration inf_pr, of that problem), the step's max-norm in Ipopt's scaled unknowns, its
  // fraction. If asked, stops Ipopt once the program has met a feasible point within the limits.
  bool intermediate_callback(Ipopt::AlgorithmMode mode, Index iter, Number, Number inf_pr, Number, Number,
                             Number d_norm, Number, Number, Number alpha_pr, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities* cq) override {
    if (iter > 0) {
      IterationRecord& rec = history.emplace_back();
      rec.iteration = iter, rec.step_inf = alpha_pr * d_norm, rec.step_fraction = alpha_pr;
      const bool regular = mode == Ipopt::RegularMode && cq;
      rec.residual_inf = regular ? cq->unscaled_curr_nlp_constraint_violation(Ipopt::NORM_MAX) : inf_pr;
    }
    // false: User_Requested_Stop (the deadline on the wall clock; Ipopt's
    // max_cpu_time counts CPU time).
    return !(stop_when_feasible_ && p_.has_best()) && !deadline_.passed();
  }
  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*, const Number*, Index,
                         const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    solution = Eigen::Map<const Eigen::VectorXd>(x, n);
  }

 private:
  const Eigen::VectorXd& load(Index n, const Number* x) { return y_ = Eigen::Map<const Eigen::VectorXd>(x, n); }
  InverseProgram& p_;
  const Eigen::VectorXd y0_, unknown_;
  const double f_scale_;
  const bool stop_when_feasible_;
  const Deadline deadline_;
  Eigen::VectorXd y_, v_;  // the callback's point; a value handed over
  Eigen::MatrixXd J_;
};

// Ipopt's tuned options (max_iter is set per solve):
//  - L-BFGS (see the header) as extra rows of one augmented system, not 2 x history solves: 1.5x faster;
//  - monotone mu: from a feasible start as few iterations as the adaptive one, without its extra solves;
//  - fast_step_computation (no residual check or refinement: MUMPS is accurate here, the verdict judges the
//    end): over 65 solves 15 % less time per iteration, the same iteration counts, one failure fewer;
//  - tol 1e-8, relative by the objective scaling: `nearest` agrees with Gauss-Newton to 1e-13 in f, 2e-8 in
//    u (1e-7 saved < 3 % of the iterations, f drifted by 1e-10);
//  - constr_viol_tol: Ipopt's violation is |r|_inf unscaled, our test, with a margin; bound_relax_factor 0:
//    the limits are hard, every iterate within them; mumps_mem_percent 5: MUMPS' default 1000 % extra
//    workspace was a third of the time (Ipopt enlarges it and refactorises if it runs short).
bool set_options(Ipopt::OptionsList& o, double tol) {
  return o.SetStringValue("hessian_approximation", "limited-memory") &&
         o.SetStringValue("limited_memory_aug_solver", "extended") && o.SetStringValue("mu_strategy", "monotone") &&
         o.SetStringValue("fast_step_computation", "yes") && o.SetStringValue("nlp_scaling_method", "user-scaling") &&
         o.SetNumericValue("tol", 1e-8) && o.SetNumericValue("constr_viol_tol", 0.5 * tol) &&
         o.SetNumericValue("acceptable_constr_viol_tol", 0.5 * tol) && o.SetNumericValue("bound_relax_factor", 0.0) &&
         o.SetIntegerValue("mumps_mem_percent", 5);
}

class IpoptInverse final : public InverseBackend {
 public:
  explicit IpoptInverse(const InverseBackendOptions& options) : InverseBackend(options) {}
  std::string name() const override { return "ipopt"; }

 protected:
  SolveReport run(const InverseEquilibrium& problem, const InverseObjective& objective, Eigen::VectorXd* y,
                  SolveGuard& guard) override {
    if (!Ipopt::IsValid(app_)) app_ = ipopt_detail::configured_application(set_options, options_.constraint_tolerance);
    if (!Ipopt::IsValid(app_)) return guard.finish(SolveStatus::kInvalidOptions, "Ipopt refused the options");
    // The start: the first best-point candidate and the verdict's gradient scale.
    InverseProgram program(problem, objective, options_.constraint_tolerance);
    Eigen::VectorXd g, unknown = unknown_magnitudes(program);
    if (!program.cost_gradient(*y, &g))
      return guard.finish(SolveStatus::kNumericalFailure,
                          "the objective '" + objective.name() + "' cannot be evaluated at the start");
    program.residual_inf(*y);
    program.set_start(*y);
    InverseRunEnd end;  // stop_when_feasible: a feasible point met (the start, or later) is the answer
    end.stopped_feasible = options_.stop_when_feasible;
    end.how = "at the start";
    if (end.stopped_feasible && program.has_best()) return finish_inverse_solve(program, end, guard, y);
    // f over the start gradient's max-norm in Ipopt's units: a relative tol (the objectives span 1e-6..1).
    const double g0 = g.cwiseProduct(unknown).lpNorm<Eigen::Infinity>();
    Ipopt::SmartPtr<InverseTnlp> tnlp =
        new InverseTnlp(program, *y, unknown, g0 > 1e-12 ? 1 / g0 : 1.0, options_.stop_when_feasible,
                        options_.deadline);
    app_->Options()->SetIntegerValue("max_iter", options_.max_iterations);
    const Ipopt::ApplicationReturnStatus status = ipopt_detail::optimize_serialised(*app_, GetRawPtr(tnlp));
    const int iterations = guard.report().iterations = ipopt_detail::iteration_count(*app_, tnlp->history.size());
    guard.report().history = std::move(tnlp->history);
    end.has_point = tnlp->solution.size() == program.num_variables();
    end.point = std::move(tnlp->solution);
    end.own_test_passed = ipopt_detail::succeeded(status);  // refused by the verdict: kNoProgress
    end.failure = ipopt_detail::failure_status(status);
    end.how = ipopt_detail::ended_after(status, iterations);
    return finish_inverse_solve(program, end, guard, y);
  }

 private:
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app_;  // one per backend, reused by every solve
};

}  // namespace

std::unique_ptr<InverseBackend> make_ipopt_inverse_backend(const InverseBackendOptions& options) {
  return std::make_unique<IpoptInverse>(options);
}

}  // namespace ppcm
