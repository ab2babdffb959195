#include "ppcm/problems/inverse_program.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/QR>

namespace ppcm {

namespace {

// Rounding noise of a gradient in z at an attained minimum 0 (f changes by
// 1e-12 per unit of z: nothing any objective resolves).
constexpr double kAbsoluteStationarity = 1e-12;

std::vector<std::pair<int, int>> jacobian_entries(const InverseLayout& L) {
  const ForwardLayout FL{L.np};
  const int np = L.np;
  std::vector<std::pair<int, int>> entries;
  entries.reserve(kNumLimbs * (3 * (2 + np) + 5 * np + np * (np + 1) / 2) + 9);
  for (int j = 0; j < kNumLimbs; ++j) {
    // The closure of limb j: its tip frame (inputs, joints) against the
    // clamp frame at the given pose; no wrench enters it.
    for (int r = 0; r < 3; ++r) {
      const int row = FL.closure_row(j) + r;
      for (int c = 0; c < 2; ++c) entries.emplace_back(row, L.inputs() + 2 * j + c);
      for (int i = 0; i < np; ++i) entries.emplace_back(row, L.theta(j) + i);
    }
    // Joint i's torque K_p theta_i - J_i^T F: J_i moves with the joints
    // before it only, so theta_j's block is lower triangular.
    for (int i = 0; i < np; ++i) {
      const int row = FL.joint_row(j) + i;
      for (int c = 0; c < 2; ++c) entries.emplace_back(row, L.inputs() + 2 * j + c);
      for (int k = 0; k <= i; ++k) entries.emplace_back(row, L.theta(j) + k);
      for (int c = 0; c < 3; ++c) entries.emplace_back(row, L.wrench(j) + c);
    }
  }
  // F_e(pose) - F_1 - F_2 - F_3: the pose is given, so only the -I blocks.
  for (int j = 0; j < kNumLimbs; ++j)
    for (int c = 0; c < 3; ++c) entries.emplace_back(FL.platform_row() + c, L.wrench(j) + c);
  return entries;
}

bool same_point(bool known, const Eigen::VectorXd& point, const Eigen::VectorXd& y) {
  return known && point.size() == y.size() && point == y;
}

}  // namespace

std::string InverseVerdict::describe(double tolerance) const {
  std::ostringstream os;
  if (!evaluated) {
    os << "the constraints or the objective cannot be evaluated there";
  } else if (!feasible) {
    os << "|r|_inf = " << residual_inf << " > " << tolerance;
  } else if (!within_limits) {
    os << "an input is outside its limits";
  } else if (!stationary) {
    os << "not stationary: projected gradient " << projected_gradient << " > " << threshold
       << (bound_signs ? "" : ", a limit's multiplier has the wrong sign");
  } else {
    os << "objective " << value << ", |r|_inf = " << residual_inf << ", projected gradient " << projected_gradient
       << " <= " << threshold;
    if (active_bounds > 0) os << ", " << active_bounds << " input(s) at a limit";
  }
  return os.str();
}

InverseProgram::InverseProgram(const InverseEquilibrium& problem, const InverseObjective& objective, double tolerance)
    : problem_(problem),
      objective_(objective),
      n_(problem.layout().size()),
      m_(problem.layout().num_constraints()),
      tolerance_(tolerance),
      structure_(jacobian_entries(problem.layout())),
      data_(problem.make_data()) {
  const InverseLayout& L = problem.layout();
  const ForwardLayout FL{L.np};
  problem.bounds(&lower_, &upper_);
  variable_sets_.push_back({"u", L.inputs(), 6});
  for (int j = 0; j < kNumLimbs; ++j) variable_sets_.push_back({"theta_" + std::to_string(j + 1), L.theta(j), L.np});
  for (int j = 0; j < kNumLimbs; ++j) variable_sets_.push_back({"F_" + std::to_string(j + 1), L.wrench(j), 3});
  for (int j = 0; j < kNumLimbs; ++j)
    constraint_sets_.push_back({"closure_" + std::to_string(j + 1), FL.closure_row(j), 3});
  constraint_sets_.push_back({"platform", FL.platform_row(), 3});
  for (int j = 0; j < kNumLimbs; ++j)
    constraint_sets_.push_back({"joints_" + std::to_string(j + 1), FL.joint_row(j), L.np});

  const double l = characteristic_length(problem.model());
  double EI = 0.0;
  for (const auto& strip : problem.model().strips) EI += strip.bending_stiffness() / kNumLimbs;
  variable_scale_.resize(n_);
  row_scale_.resize(m_);
  for (int j = 0; j < kNumLimbs; ++j) {
    const LimbChain& chain = problem.forward().chain(j);
    const double sqrt_k = std::sqrt(chain.passive_stiffness(0));
    variable_scale_.segment<2>(2 * j) << l, 1.0;
    variable_scale_.segment(L.theta(j), L.np) = chain.passive_stiffness.cwiseSqrt().cwiseInverse();
    variable_scale_.segment<3>(L.wrench(j)) << 2 * sqrt_k / chain.strip_length, 2 * sqrt_k / chain.strip_length,
        sqrt_k;
    row_scale_.segment<3>(FL.closure_row(j)) << l, l, 1.0;
    row_scale_.segment(FL.joint_row(j), L.np).setConstant(EI / l);
  }
  row_scale_.segment<3>(FL.platform_row()) << 1.0, 1.0, l;
}

bool InverseProgram::within_bounds(const Eigen::VectorXd& y) const {
  return y.size() == n_ && (y.array() >= lower_.array()).all() && (y.array() <= upper_.array()).all();
}

bool InverseProgram::cost(const Eigen::VectorXd& y, double* f) {
  if (!same_point(f_known_, f_point_, y)) {
    f_point_ = y;
    f_known_ = true;
    double v = HUGE_VAL;
    f_ok_ = objective_.evaluate(problem_, y, &v, nullptr) && std::isfinite(v);
    if (!f_ok_) ++failed_cost_;
    f_ = f_ok_ ? v : HUGE_VAL;
    offer_if_both_known();
  }
  *f = f_;
  return f_ok_;
}

bool InverseProgram::cost_gradient(const Eigen::VectorXd& y, Eigen::VectorXd* g) {
  if (!same_point(g_known_, g_point_, y)) {
    g_point_ = y;
    g_known_ = true;
    double v = HUGE_VAL;
    g_ok_ = objective_.evaluate(problem_, y, &v, &g_) && std::isfinite(v) && g_.allFinite();
    if (!g_ok_) ++failed_cost_;
    if (!same_point(f_known_, f_point_, y)) {  // the value (or its failure) comes with the gradient
      f_point_ = y;
      f_known_ = true;
      f_ok_ = g_ok_;
      f_ = g_ok_ ? v : HUGE_VAL;
      offer_if_both_known();
    }
  }
  if (g_ok_) *g = g_;
  return g_ok_;
}

bool InverseProgram::constraints(const Eigen::VectorXd& y, Eigen::VectorXd* c) {
  if (!evaluate_constraints(y, /*jacobian=*/false)) return false;
  *c = c_;
  return true;
}

bool InverseProgram::constraint_jacobian(const Eigen::VectorXd& y, Eigen::MatrixXd* J) {
  if (!evaluate_constraints(y, /*jacobian=*/true)) return false;
  *J = J_;
  return true;
}

bool InverseProgram::evaluate_constraints(const Eigen::VectorXd& y, bool jacobian) {
  const bool cached = jacobian ? same_point(J_known_, J_point_, y) : same_point(c_known_, c_point_, y);
  if (!cached) {
    const bool ok = problem_.evaluate(y, &c_, jacobian ? &J_ : nullptr, data_) && c_.allFinite() &&
                    (!jacobian || J_.allFinite());
    c_point_ = y;  // the constraints come with the Jacobian
    c_known_ = true;
    c_ok_ = ok;
    c_inf_ = ok ? c_.lpNorm<Eigen::Infinity>() : HUGE_VAL;
    if (jacobian) {
      J_point_ = y;
      J_known_ = true;
      J_ok_ = ok;
    }
    offer_if_both_known();
  }
  return jacobian ? J_ok_ : c_ok_;
}

double InverseProgram::residual_inf(const Eigen::VectorXd& y) {
  Eigen::VectorXd c;
  return constraints(y, &c) ? c_inf_ : HUGE_VAL;
}

void InverseProgram::offer(const Eigen::VectorXd& y, double f, double r_inf) {
  if (std::isfinite(f) && r_inf <= tolerance_ && f < best_value_ && within_bounds(y)) {
    best_value_ = f;
    best_y_ = y;
  }
}

void InverseProgram::offer_if_both_known() {
  if (f_known_ && f_ok_ && c_known_ && c_ok_ && f_point_ == c_point_) offer(f_point_, f_, c_inf_);
}

void InverseProgram::set_start(const Eigen::VectorXd& y0) {
  verdict_known_ = false;
  Eigen::VectorXd g;
  start_gradient_ = cost_gradient(y0, &g) ? g.cwiseProduct(variable_scale_).lpNorm<Eigen::Infinity>() : 0.0;
}

InverseVerdict InverseProgram::judge(const Eigen::VectorXd& y) {
  if (same_point(verdict_known_, verdict_point_, y)) return verdict_;
  verdict_ = judge_uncached(y);  // may set the start (and so clear the cache) first
  verdict_point_ = y;
  verdict_known_ = true;
  return verdict_;
}

InverseVerdict InverseProgram::judge_uncached(const Eigen::VectorXd& y) {
  InverseVerdict v;
  Eigen::MatrixXd J;
  Eigen::VectorXd g;
  v.evaluated = y.size() == n_ && y.allFinite() && constraint_jacobian(y, &J) && cost_gradient(y, &g);
  if (!v.evaluated) return v;
  if (start_gradient_ < 0) set_start(y);
  cost(y, &v.value);
  v.residual_inf = c_inf_;
  v.feasible = v.residual_inf <= tolerance_;
  v.within_limits = within_bounds(y);

  // In z = y ./ s: grad_z f = s .* g, d r / d z = J diag(s).
  const Eigen::VectorXd z = y.cwiseQuotient(variable_scale_);
  const Eigen::VectorXd lower_z = lower_.cwiseQuotient(variable_scale_);
  const Eigen::VectorXd upper_z = upper_.cwiseQuotient(variable_scale_);
  const Eigen::VectorXd gz = g.cwiseProduct(variable_scale_);
  const double gradient = gz.lpNorm<Eigen::Infinity>();
  v.threshold = kStationarityTolerance * std::max(gradient, start_gradient_) + kAbsoluteStationarity;
  // A bound is active where z is within kActiveLimitDistance of it: the
  // active-set backends end on it, an interior-point one (ipopt) just inside.
  const auto on = [&](double a, double b) { return std::isfinite(b) && std::abs(a - b) <= kActiveLimitDistance; };
  std::vector<std::pair<int, double>> active;  // index, +1 lower / -1 upper
  for (int i = 0; i < n_; ++i) {
    if (on(z(i), lower_z(i))) active.emplace_back(i, 1.0);
    else if (on(z(i), upper_z(i))) active.emplace_back(i, -1.0);
  }
  v.active_bounds = static_cast<int>(active.size());
  Eigen::MatrixXd A(n_, m_ + v.active_bounds);
  A.leftCols(m_) = (J * variable_scale_.asDiagonal()).transpose();
  A.rightCols(v.active_bounds).setZero();
  for (int k = 0; k < v.active_bounds; ++k) A(active[k].first, m_ + k) = 1.0;
  const Eigen::VectorXd multipliers = A.colPivHouseholderQr().solve(gz);
  v.projected_gradient = (gz - A * multipliers).lpNorm<Eigen::Infinity>();
  // At a lower bound g = ... + mu e_i with mu >= 0 (moving inwards must not
  // decrease f); at an upper bound mu <= 0.
  for (int k = 0; k < v.active_bounds; ++k)
    v.bound_signs = v.bound_signs && active[k].second * multipliers(m_ + k) >= -v.threshold;
  v.stationary = v.bound_signs && v.projected_gradient <= v.threshold;
  return v;
}

}  // namespace ppcm
