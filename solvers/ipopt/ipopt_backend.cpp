#include "ppcm/solvers/ipopt/ipopt_backends.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include <Eigen/SVD>
#include <IpIpoptApplication.hpp>
#include <IpOptionsList.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

#include "ipopt_common.hpp"
#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/state_conversion.hpp"

namespace ppcm {
namespace {

using Ipopt::Index;
using Ipopt::Number;

// Ipopt's view of EnergyEquilibrium: minimise V(theta, pose) subject to the
// 9 closure constraints c(x) = 0, with exact first and second derivatives.
// Ipopt's Lagrangian is sigma f + lambda_ipopt . g while ppcm's is
// sigma V - lambda . c, so lambda = -lambda_ipopt throughout.
class EnergyTnlp final : public Ipopt::TNLP {
 public:
  EnergyTnlp(const EnergyEquilibrium& problem, const Eigen::VectorXd& x0, const Multipliers& lambda0,
             int max_iterations, const Deadline& deadline)
      : problem_(&problem),
        layout_(problem.layout()),
        data_(problem.make_data()),
        x0_(x0),
        lambda0_(lambda0),
        x_(layout_.size()),
        kinematics_x_(layout_.size()),
        c_(EnergyLayout::kNumConstraints),
        gradient_(layout_.size()),
        limb_hessian_(layout_.np, layout_.np),
        deadline_(deadline) {
    history_.reserve(max_iterations + 1);
  }

  // For another solve of a problem of the same size (the same sparsity):
  // what ReOptimizeTNLP needs, the same TNLP object. Forgets the last run.
  void rebind(const EnergyEquilibrium& problem, const Eigen::VectorXd& x0, const Multipliers& lambda0,
              int max_iterations, const Deadline& deadline) {
    problem_ = &problem;
    data_ = problem.make_data();
    x0_ = x0;
    lambda0_ = lambda0;
    kinematics_valid_ = false;
    deadline_ = deadline;
    history_.clear();
    history_.reserve(max_iterations + 1);
    has_solution_ = false;
  }
  int np() const { return layout_.np; }

  // After OptimizeTNLP: the last iterate Ipopt handed back (ppcm's signs).
  bool has_solution() const { return has_solution_; }
  const Eigen::VectorXd& solution() const { return solution_; }
  const Multipliers& solution_multipliers() const { return solution_lambda_; }
  const std::vector<IterationRecord>& history() const { return history_; }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    const int np = layout_.np;
    n = layout_.size();
    m = EnergyLayout::kNumConstraints;
    nnz_jac_g = EnergyLayout::kNumConstraints * (np + 3);  // limb j's rows: theta_j and pose
    nnz_h_lag = kNumLimbs * np * (np + 1) / 2 + 6;        // lower triangles of the diagonal blocks
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) override {
    // No bounds (beyond nlp_lower/upper_bound_inf = -/+1e19): the equilibrium
    // is unconstrained apart from the closure.
    std::fill(x_l, x_l + n, -2e19);
    std::fill(x_u, x_u + n, 2e19);
    std::fill(g_l, g_l + m, 0.0);
    std::fill(g_u, g_u + m, 0.0);
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U, Index m,
                          bool init_lambda, Number* lambda) override {
    if (init_x) Eigen::Map<Eigen::VectorXd>(x, n) = x0_;
    if (init_z) {  // asked for with warm_start_init_point; no bounds, so no bound multipliers
      std::fill(z_L, z_L + n, 0.0);
      std::fill(z_U, z_U + n, 0.0);
    }
    if (init_lambda) Eigen::Map<Eigen::VectorXd>(lambda, m) = -lambda0_;
    return true;
  }

  bool eval_f(Index n, const Number* x, bool, Number& f) override {
    load(n, x);
    f = problem_->energy(x_);
    return std::isfinite(f);
  }

  bool eval_grad_f(Index n, const Number* x, bool, Number* grad) override {
    load(n, x);
    problem_->energy_gradient(x_, &gradient_);
    Eigen::Map<Eigen::VectorXd>(grad, n) = gradient_;
    return gradient_.allFinite();
  }

  bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
    load(n, x);
    if (!update_kinematics()) return false;
    Eigen::Map<Eigen::VectorXd>(g, m) = c_;
    return true;
  }

  bool eval_jac_g(Index n, const Number* x, bool, Index, Index, Index* rows, Index* cols,
                  Number* values) override {
    const int np = layout_.np;
    if (values == nullptr) {
      Index k = 0;
      for (int j = 0; j < kNumLimbs; ++j)
        for (int r = 0; r < 3; ++r) {
          const Index row = layout_.constraint_row(j) + r;
          for (int i = 0; i < np; ++i, ++k) rows[k] = row, cols[k] = layout_.theta(j) + i;
          for (int i = 0; i < 3; ++i, ++k) rows[k] = row, cols[k] = layout_.pose() + i;
        }
      return true;
    }
    load(n, x);
    if (!update_kinematics()) return false;
    Index k = 0;
    for (int j = 0; j < kNumLimbs; ++j)
      for (int r = 0; r < 3; ++r) {
        for (int i = 0; i < np; ++i) values[k++] = data_.A_theta[j](r, i);
        for (int i = 0; i < 3; ++i) values[k++] = data_.A_pose[j](r, i);
      }
    return true;
  }

  bool eval_h(Index n, const Number* x, bool, Number sigma, Index m, const Number* lambda_ipopt, bool, Index,
              Index* rows, Index* cols, Number* values) override {
    const int np = layout_.np;
    if (values == nullptr) {
      Index k = 0;
      for (int j = 0; j < kNumLimbs; ++j)
        for (int r = 0; r < np; ++r)
          for (int c = 0; c <= r; ++c, ++k) rows[k] = layout_.theta(j) + r, cols[k] = layout_.theta(j) + c;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c <= r; ++c, ++k) rows[k] = layout_.pose() + r, cols[k] = layout_.pose() + c;
      return true;
    }
    load(n, x);
    if (!update_kinematics()) return false;
    const Multipliers lambda = -Eigen::Map<const Multipliers>(lambda_ipopt, m);
    Index k = 0;
    for (int j = 0; j < kNumLimbs; ++j) {
      problem_->hessian_limb_block(j, lambda.segment<3>(3 * j), sigma, data_, limb_hessian_);
      for (int r = 0; r < np; ++r)
        for (int c = 0; c <= r; ++c) values[k++] = limb_hessian_(r, c);
    }
    const Eigen::Matrix3d pose_hessian = problem_->hessian_pose_block(x_, lambda);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c <= r; ++c) values[k++] = pose_hessian(r, c);
    return limb_hessian_.allFinite() && pose_hessian.allFinite();
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*, const Number*, Index m,
                         const Number*, const Number* lambda_ipopt, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    solution_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    solution_lambda_ = -Eigen::Map<const Multipliers>(lambda_ipopt, m);
    has_solution_ = true;
  }

  // One record per iteration after the start. residual_inf holds
  // max(inf_pr, inf_du): Ipopt's max-norm of the closure violation c and of
  // the Lagrangian gradient (unscaled, since nlp_scaling_method is none; in
  // the restoration phase inf_du is that of the restoration problem). These
  // are the energy form's KKT conditions, equal to the forward residual's
  // rows up to the change of moment point; the forward residual itself is
  // evaluated only at the end. step_inf is the accepted primal step (joints
  // and pose; Ipopt's d_norm leaves out the multipliers).
  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number inf_pr, Number inf_du, Number,
                             Number d_norm, Number, Number, Number alpha_pr, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    if (iter > 0) {
      IterationRecord rec;
      rec.iteration = iter;
      rec.residual_inf = std::max(inf_pr, inf_du);
      rec.step_inf = alpha_pr * d_norm;
      rec.step_fraction = alpha_pr;
      history_.push_back(rec);
    }
    return !deadline_.passed();  // false: User_Requested_Stop (wall clock; Ipopt's max_cpu_time is CPU time)
  }

 private:
  void load(Index n, const Number* x) { x_ = Eigen::Map<const Eigen::VectorXd>(x, n); }

  // Kinematics, c and its Jacobian blocks at x_, unless data_ already holds
  // them (Ipopt asks for g, its Jacobian and the Hessian at the same x).
  bool update_kinematics() {
    if (kinematics_valid_ && kinematics_x_ == x_) return true;
    kinematics_valid_ = problem_->evaluate_constraints(x_, &c_, data_);
    kinematics_x_ = x_;
    return kinematics_valid_;
  }

  const EnergyEquilibrium* problem_;
  const EnergyLayout layout_;
  EnergyData data_;
  Eigen::VectorXd x0_;
  Multipliers lambda0_;
  Eigen::VectorXd x_;             // the point of the current callback
  Eigen::VectorXd kinematics_x_;  // the point data_ and c_ belong to
  bool kinematics_valid_ = false;
  Eigen::VectorXd c_;
  Eigen::VectorXd gradient_;
  Eigen::MatrixXd limb_hessian_;
  std::vector<IterationRecord> history_;
  Deadline deadline_;
  bool has_solution_ = false;
  Eigen::VectorXd solution_;
  Multipliers solution_lambda_ = Multipliers::Zero();
};

// Where the closure Jacobian A counts as singular: singular values below
// this fraction of the largest. Parallel straight strips (docs/model.md §14) give
// 1e-9 and below; the bent configurations of the tests, 1e-2.
constexpr double kSingularClosure = 1e-6;
// The second run starts at an equilibrium and only straightens what the
// self-stress held: a few iterations where it works (0 to 3 measured); where
// it does not, the closure was not singular enough and it would creep.
constexpr int kMaxSecondRunIterations = 10;

// The closure Jacobian A at x through its singular values: whether it
// counts as singular, and the multipliers of least norm that make x
// stationary, A^T lambda = grad V in least squares with the singular
// directions of A left out (no self-stress along them).
struct ClosureSingularity {
  bool singular = false;
  double largest_singular_value = 0.0;
  Multipliers least_norm_multipliers = Multipliers::Zero();
};

ClosureSingularity closure_singularity(const EnergyEquilibrium& energy, const Eigen::VectorXd& x) {
  EnergyData data = energy.make_data();
  Eigen::VectorXd gradient;
  Eigen::MatrixXd A;
  energy.evaluate_constraints(x, nullptr, data);
  energy.constraint_jacobian(data, &A);
  energy.energy_gradient(x, &gradient);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A.transpose(), Eigen::ComputeThinU | Eigen::ComputeThinV);
  svd.setThreshold(kSingularClosure);
  ClosureSingularity out;
  const Eigen::VectorXd& sv = svd.singularValues();
  out.largest_singular_value = sv(0);
  out.singular = sv(sv.size() - 1) < kSingularClosure * sv(0);
  out.least_norm_multipliers = svd.solve(gradient);
  return out;
}

class IpoptBackend final : public ForwardBackend {
 public:
  IpoptBackend(const ForwardBackendOptions& o, const IpoptForwardConfig& config) : options_(o), config_(config) {}
  std::string name() const override { return config_.name.empty() ? "ipopt" : config_.name; }

  // Two runs where the closure is singular at the answer. Near parallel
  // straight strips the multipliers are not determined (docs/model.md §14), and
  // Ipopt's exact KKT steps, unregularised because its inertia test does not
  // see the near-singularity, move them far along the self-stress
  // direction: the answer is an equilibrium of the model, but with an
  // arbitrary self-stress (e.g. the outer strips at their buckling load
  // under a platform weight), which changes the stiffness and stability
  // reported. So where the first run ends at a singular closure, a second
  // run starts there from the least-norm multipliers with Ipopt's
  // constraint regularisation always on (perturb_always_cd, delta_c fixed):
  // it freezes the multipliers along directions whose singular value s has
  // s^2 << delta_c and is Newton's step where s^2 >> delta_c, like the
  // minimum-norm steps of the reference backends. Regularising every solve
  // instead would slow convergence where s^2 ~ delta_c (near, not at, the
  // straight configuration).
  SolveReport solve(const ForwardEquilibrium& problem, Eigen::VectorXd* x) override {
    SolveGuard finish(name());
    if (!finish.open(options_, *x, problem.layout().size())) return finish.report();
    SolveReport& rep = finish.report();
    std::ostringstream os;
    if (!initialize()) return finish(SolveStatus::kInvalidOptions, "Ipopt refused the options");

    const EnergyEquilibrium energy(problem.manipulator(), problem.inputs(), problem.load());
    // The multipliers start from the incoming wrenches, zero for a guess or
    // the straight state: Ipopt's own least-squares estimate at a bowed
    // straight state is the self-stress that holds the bow (the strips'
    // buckling load), the very thing to avoid.
    Run run = optimize(energy, energy_variables(problem, *x), tip_multipliers(problem, *x), 0.0,
                       options_.max_iterations, &rep);
    if (!run.has_solution) {
      os << "Ipopt ended with " << ipopt_detail::status_name(run.status) << " before returning an iterate";
      return finish(ipopt_detail::failure_status(run.status), os.str());
    }
    rep.residual_inf = forward_residual(problem, run, x);

    bool least_norm = false;
    if (run.succeeded()) {
      const ClosureSingularity closure = closure_singularity(energy, run.x);
      if (closure.singular) {
        const double delta_c = std::pow(10 * kSingularClosure * closure.largest_singular_value, 2);
        Run second = optimize(energy, run.x, closure.least_norm_multipliers, delta_c,
                              std::min(options_.max_iterations, kMaxSecondRunIterations), &rep);
        Eigen::VectorXd x2;
        const double r2 = second.has_solution ? forward_residual(problem, second, &x2) : HUGE_VAL;
        if (second.succeeded() && r2 <= options_.residual_tolerance) {
          x->swap(x2);
          rep.residual_inf = r2;
          run = second;
          least_norm = true;
        }
      }
    }
    if (!std::isfinite(rep.residual_inf)) {
      os << "Ipopt ended with " << ipopt_detail::status_name(run.status)
         << " at a state whose residual cannot be evaluated";
      return finish(SolveStatus::kNumericalFailure, os.str());
    }
    if (run.succeeded() && rep.residual_inf <= options_.residual_tolerance) {
      os << "converged in " << rep.iterations << " iterations, |r|_inf = " << rep.residual_inf;
      if (least_norm) os << " (singular closure: the tip wrenches are the least-norm ones)";
      return finish(SolveStatus::kConverged, os.str());
    }
    if (run.succeeded()) {
      os << "Ipopt reported " << ipopt_detail::status_name(run.status) << " after " << rep.iterations
         << " iterations, but the forward residual |r|_inf = " << rep.residual_inf << " is above the tolerance "
         << options_.residual_tolerance;
      return finish(SolveStatus::kNoProgress, os.str());
    }
    os << "Ipopt ended with " << ipopt_detail::status_name(run.status) << " after " << rep.iterations
       << " iterations, |r|_inf = " << rep.residual_inf;
    return finish(ipopt_detail::failure_status(run.status), os.str());
  }

 private:
  struct Run {
    Ipopt::ApplicationReturnStatus status = Ipopt::Internal_Error;
    // The last iterate Ipopt handed back (ppcm's signs), if any.
    bool has_solution = false;
    Eigen::VectorXd x;
    Multipliers lambda = Multipliers::Zero();
    // Solved_To_Acceptable_Level counts: the forward residual decides.
    bool succeeded() const { return ipopt_detail::succeeded(status); }
  };

  // One Ipopt run from (x0, lambda0); delta_c > 0 keeps that constraint
  // regularisation on in every step. Adds its iterations and history to rep.
  Run optimize(const EnergyEquilibrium& energy, const Eigen::VectorXd& x0, const Multipliers& lambda0,
               double delta_c, int max_iterations, SolveReport* rep) {
    Ipopt::OptionsList& o = *app_->Options();
    o.SetIntegerValue("max_iter", max_iterations);
    o.SetStringValue("perturb_always_cd", delta_c > 0 ? "yes" : "no");
    if (delta_c > 0) o.SetNumericValue("jacobian_regularization_value", delta_c);
    Run run;
    // warm_start: the same TNLP again where the size is unchanged, and
    // Ipopt told so (warm_start_same_structure), so that ReOptimizeTNLP keeps
    // its NLP adapter, algorithm objects and MUMPS' symbolic analysis.
    const bool same_structure = config_.warm_start && Ipopt::IsValid(tnlp_) && tnlp_->np() == energy.layout().np;
    if (same_structure) {
      tnlp_->rebind(energy, x0, lambda0, max_iterations, options_.deadline);
    } else {
      tnlp_ = new EnergyTnlp(energy, x0, lambda0, max_iterations, options_.deadline);
    }
    const Ipopt::SmartPtr<Ipopt::TNLP> tnlp(Ipopt::GetRawPtr(tnlp_));
    if (config_.warm_start) {
      o.SetStringValue("warm_start_same_structure", same_structure ? "yes" : "no");
      run.status = same_structure ? ipopt_detail::reoptimize_serialised(*app_, tnlp)
                                  : ipopt_detail::optimize_serialised(*app_, tnlp);
    } else {
      run.status = ipopt_detail::optimize_serialised(*app_, tnlp);
    }
    const EnergyTnlp& t = *tnlp_;
    run.has_solution = t.has_solution();
    if (run.has_solution) {
      run.x = t.solution();
      run.lambda = t.solution_multipliers();
    }
    const Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app_->Statistics();
    const int done = rep->iterations;
    for (IterationRecord rec : t.history()) {
      rec.iteration += done;
      rep->history.push_back(rec);
    }
    rep->iterations += Ipopt::IsValid(stats) ? stats->IterationCount() : static_cast<int>(t.history().size());
    if (!config_.warm_start) tnlp_ = nullptr;  // one TNLP per run, as before
    return run;
  }

  // The forward state of the run's last iterate and its forward residual
  // |r|_inf, the judge of every backend (infinite where it cannot be evaluated).
  static double forward_residual(const ForwardEquilibrium& problem, const Run& run, Eigen::VectorXd* state) {
    *state = forward_state(problem, run.x, run.lambda);
    ForwardData data = problem.make_data();
    Eigen::VectorXd r;
    if (!problem.evaluate(*state, &r, nullptr, data) || !r.allFinite()) return HUGE_VAL;
    return r.lpNorm<Eigen::Infinity>();
  }

  // One application per backend, set up on first use and reused by every
  // solve (continuation calls solve many times).
  bool initialize() {
    if (Ipopt::IsValid(app_)) return true;
    app_ = ipopt_detail::new_silent_application();
    if (!Ipopt::IsValid(app_)) return false;
    Ipopt::OptionsList& o = *app_->Options();
    // The internal NLP is then ours, so inf_pr / inf_du are in ppcm's units.
    bool ok = o.SetStringValue("nlp_scaling_method", "none") &&
              // The forward residual's rows are the KKT conditions up to a change
              // of moment point (at most a lever of ~|o| ~ 0.3 m on the moment
              // row), so a tenth of the tolerance on each leaves room for it.
              o.SetNumericValue("tol", 0.1 * options_.residual_tolerance) &&
              o.SetNumericValue("dual_inf_tol", 0.1 * options_.residual_tolerance) &&
              o.SetNumericValue("constr_viol_tol", 0.1 * options_.residual_tolerance) &&
              o.SetNumericValue("compl_inf_tol", 0.1 * options_.residual_tolerance) &&
              // The multipliers given in get_starting_point are used.
              o.SetStringValue("warm_start_init_point", "yes") &&
              // delta_c = jacobian_regularization_value, fixed (see solve).
              o.SetNumericValue("jacobian_regularization_exponent", 0.0);
    // MUMPS' working space beyond its estimate (Ipopt's default 1000 %: it
    // allocates and touches eleven times the estimate at every
    // factorisation; Ipopt doubles it again where MUMPS runs short).
    if (config_.mumps_mem_percent > 0) ok = ok && o.SetIntegerValue("mumps_mem_percent", config_.mumps_mem_percent);
    ok = ok && ipopt_detail::initialize_without_option_file(*app_);
    if (!ok) app_ = nullptr;
    return ok;
  }

  ForwardBackendOptions options_;
  IpoptForwardConfig config_;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app_;
  Ipopt::SmartPtr<EnergyTnlp> tnlp_;  // kept between solves with warm_start
};

}  // namespace

std::unique_ptr<ForwardBackend> make_ipopt_backend(const ForwardBackendOptions& options) {
  return std::make_unique<IpoptBackend>(options, IpoptForwardConfig{});
}

IpoptForwardConfig ipopt_warm_forward_config() {
  IpoptForwardConfig c;
  c.warm_start = true;
  c.mumps_mem_percent = 10;
  c.name = "ipopt-warm";
  return c;
}

std::unique_ptr<ForwardBackend> make_ipopt_backend(const ForwardBackendOptions& options,
                                                   const IpoptForwardConfig& config) {
  return std::make_unique<IpoptBackend>(options, config);
}

}  // namespace ppcm
