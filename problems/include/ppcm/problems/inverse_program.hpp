// The redundant inverse problem as one nonlinear program, posed once for
// every inverse backend (after ifopt): named variable sets with their
// bounds and typical magnitudes, the constraint set (the forward residual at
// the asked pose) with its sparsity and row magnitudes, the cost (any
// InverseObjective), a one-point cache of each evaluation, the best
// feasible point met, and the verdict that every backend's end point goes
// through (finish_inverse_solve in solvers/base judges with it).
//
//   min f(y)  s.t.  r(y) = 0 (|r|_inf <= tolerance),  lower <= y <= upper
//
// Typical magnitudes (a backend works on z = y ./ variable_scale):
//   q in the mean strip length l, psi in rad (the metric of `nearest`);
//   each passive joint in 1/sqrt(k) (the elastic energy is 1/2 |z|^2);
//   tip forces in 2 sqrt(k)/L and moments in sqrt(k) (k of the limb's first
//   joint): a unit step of any of them changes the joint torques alike
//   (moment arms ~ L/2). Rows: closure in (l, l, rad), joint torques in the
//   torque of a strip bent to 1 rad over its length (EI/l), platform in
//   (N, N, N l).
//
// The verdict (judge): feasible |r|_inf <= tolerance; every input within its
// limits; first-order optimality in z: the objective gradient less its
// least-squares part in the span of the constraint gradients and of the
// active bounds' normals (the projected gradient) is at most
// kStationarityTolerance times the larger of |grad_z f|_inf there and at the
// start (so that an objective whose minimum is 0 can pass), plus 1e-12
// (rounding noise at an attained 0); and the active bounds' multipliers have
// the sign of a minimum. A bound is active within kActiveLimitDistance.
// Measured at converged points (n = 20): 1e-14..1e-10
// relative on `nearest` and `min-energy` from tracked starts, up to 1e-7 on
// the stiffness objectives and 2e-6 from some multistart seeds.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "ppcm/problems/inverse_equilibrium.hpp"
#include "ppcm/problems/inverse_objectives.hpp"

namespace ppcm {

inline constexpr double kStationarityTolerance = 1e-5;  // relative projected gradient in z
// A limit counts active within this distance in z (25 nm of q, 0.1 urad of
// psi): ipopt (tol 1e-8) ends an optimum on a limit 1e-11..1e-8 inside it.
// That near, with the gradient pushing into the limit, the point is
// first-order stationary: reaching the limit changes f by at most
// 1e-7 |grad_z f|, far below the stationarity tolerance.
inline constexpr double kActiveLimitDistance = 1e-7;

struct VariableSet {
  std::string name;  // "u", "theta_1".."theta_3", "F_1".."F_3"
  int offset = 0, size = 0;
};
struct ConstraintSet {
  std::string name;  // "closure_1".."closure_3", "platform", "joints_1".."joints_3"
  int row = 0, size = 0;
};

// How an end point fares against the verdict.
struct InverseVerdict {
  bool evaluated = false;      // constraints and objective finite there
  bool feasible = false;
  bool within_limits = false;
  bool stationary = false;
  double residual_inf = HUGE_VAL;
  double value = HUGE_VAL;
  double projected_gradient = HUGE_VAL;
  double threshold = 0.0;
  int active_bounds = 0;
  bool bound_signs = true;

  bool passed() const { return evaluated && feasible && within_limits && stationary; }
  // "|r|_inf = ..., projected gradient ... <= ..." when passed; else the first
  // test that failed, with its numbers.
  std::string describe(double tolerance) const;
};

class InverseProgram {
 public:
  InverseProgram(const InverseEquilibrium& problem, const InverseObjective& objective, double tolerance);

  const InverseEquilibrium& problem() const { return problem_; }
  const InverseObjective& objective() const { return objective_; }
  int num_variables() const { return n_; }
  int num_constraints() const { return m_; }
  double tolerance() const { return tolerance_; }
  const std::vector<VariableSet>& variable_sets() const { return variable_sets_; }
  const std::vector<ConstraintSet>& constraint_sets() const { return constraint_sets_; }
  const Eigen::VectorXd& lower() const { return lower_; }
  const Eigen::VectorXd& upper() const { return upper_; }
  const Eigen::VectorXd& variable_scale() const { return variable_scale_; }
  const Eigen::VectorXd& row_scale() const { return row_scale_; }
  // (row, column) of every entry of the constraint Jacobian that can be
  // nonzero: limb j's closure rows touch (q_j, psi_j, theta_j), its joint
  // rows (q_j, psi_j, the lower triangle of theta_j's block, F_j), the
  // platform rows the diagonals of F_1..F_3.
  const std::vector<std::pair<int, int>>& jacobian_structure() const { return structure_; }
  bool within_bounds(const Eigen::VectorXd& y) const;

  // Evaluations, each cached for its last point; false where the value is
  // not finite (a failed objective is counted). Every point where both the
  // objective and the constraints are known is offered as the best feasible.
  bool cost(const Eigen::VectorXd& y, double* f);
  bool cost_gradient(const Eigen::VectorXd& y, Eigen::VectorXd* g);
  bool constraints(const Eigen::VectorXd& y, Eigen::VectorXd* c);
  bool constraint_jacobian(const Eigen::VectorXd& y, Eigen::MatrixXd* J);
  double residual_inf(const Eigen::VectorXd& y);  // +inf where not evaluable
  int failed_cost_evaluations() const { return failed_cost_; }

  // The best feasible point within the bounds met so far (lowest f).
  void offer(const Eigen::VectorXd& y, double f, double r_inf);
  bool has_best() const { return best_value_ < HUGE_VAL; }
  double best_value() const { return best_value_; }
  const Eigen::VectorXd& best_y() const { return best_y_; }

  // The gradient scale the stationarity test is relative to: |grad_z f|_inf
  // at the start. Set once by the backend (or by judge, at the first call).
  void set_start(const Eigen::VectorXd& y0);
  // Cached for its last point (set_start clears it: the threshold depends on the start).
  InverseVerdict judge(const Eigen::VectorXd& y);

 private:
  void offer_if_both_known();
  bool evaluate_constraints(const Eigen::VectorXd& y, bool jacobian);  // into c_ (and J_), cached
  InverseVerdict judge_uncached(const Eigen::VectorXd& y);

  const InverseEquilibrium& problem_;
  const InverseObjective& objective_;
  const int n_, m_;
  const double tolerance_;
  std::vector<VariableSet> variable_sets_;
  std::vector<ConstraintSet> constraint_sets_;
  Eigen::VectorXd lower_, upper_, variable_scale_, row_scale_;
  std::vector<std::pair<int, int>> structure_;
  ForwardData data_;
  // caches: the point each value belongs to
  Eigen::VectorXd f_point_, g_point_, c_point_, J_point_;
  bool f_known_ = false, f_ok_ = false, g_known_ = false, g_ok_ = false, c_known_ = false, c_ok_ = false,
       J_known_ = false, J_ok_ = false;
  double f_ = HUGE_VAL, c_inf_ = HUGE_VAL;
  Eigen::VectorXd g_, c_;
  Eigen::MatrixXd J_;
  int failed_cost_ = 0;
  double best_value_ = HUGE_VAL;
  Eigen::VectorXd best_y_;
  double start_gradient_ = -1.0;  // unset
  Eigen::VectorXd verdict_point_;
  bool verdict_known_ = false;
  InverseVerdict verdict_;
};

}  // namespace ppcm
