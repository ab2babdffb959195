#include "ppcm/problems/inverse_objectives.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "ppcm/problems/compliance_sensitivity.hpp"

namespace ppcm {

double characteristic_length(const Model& m) {
  double l = 0;
  for (const auto& s : m.strips) l += s.length / kNumLimbs;
  return l;
}

NearestObjective::NearestObjective(const Inputs& reference, double length) {
  distance_.reference = reference;
  for (int i = 0; i < 6; ++i) distance_.weights(i) = i % 2 == 0 ? 1.0 / (length * length) : 1.0;
}

bool NearestObjective::evaluate(const InverseEquilibrium& p, const Eigen::VectorXd& y, double* v,
                                Eigen::VectorXd* g) const {
  const Inputs d = y.head<6>() - reference();
  *v = 0.5 * d.dot(weights().cwiseProduct(d));
  if (g) {
    g->setZero(p.layout().size());
    g->head<6>() = weights().cwiseProduct(d);
  }
  return true;
}

bool NearestObjective::residuals(const InverseEquilibrium& p, const Eigen::VectorXd& y, Eigen::VectorXd* r,
                                 Eigen::MatrixXd* J) const {
  const Inputs sqrt_w = weights().cwiseSqrt();
  *r = sqrt_w.cwiseProduct(y.head<6>() - reference());
  if (J) {
    J->setZero(6, p.layout().size());
    J->leftCols<6>() = sqrt_w.asDiagonal();
  }
  return true;
}

namespace {

class MinEnergyObjective final : public InverseObjective {
 public:
  std::string name() const override { return "min-energy"; }
  bool evaluate(const InverseEquilibrium& p, const Eigen::VectorXd& y, double* v, Eigen::VectorXd* g) const override {
    const InverseLayout& L = p.layout();
    *v = 0;
    if (g) g->setZero(L.size());
    for (int j = 0; j < kNumLimbs; ++j) {
      const Eigen::VectorXd& k = p.forward().chain(j).passive_stiffness;
      const auto th = y.segment(L.theta(j), L.np);
      *v += 0.5 * th.dot(k.cwiseProduct(th));
      if (g) g->segment(L.theta(j), L.np) = k.cwiseProduct(th);
    }
    return true;
  }
  ObjectiveForms forms() const override { return kValueAndGradient | kLeastSquares; }
  int num_residuals(const InverseLayout& L) const override { return 3 * L.np; }
  // sqrt(k_p) theta, limb by limb.
  bool residuals(const InverseEquilibrium& p, const Eigen::VectorXd& y, Eigen::VectorXd* r,
                 Eigen::MatrixXd* J) const override {
    const InverseLayout& L = p.layout();
    r->resize(3 * L.np);
    if (J) J->setZero(3 * L.np, L.size());
    for (int j = 0; j < kNumLimbs; ++j) {
      const Eigen::VectorXd sqrt_k = p.forward().chain(j).passive_stiffness.cwiseSqrt();
      r->segment(j * L.np, L.np) = sqrt_k.cwiseProduct(y.segment(L.theta(j), L.np));
      if (J) J->block(j * L.np, L.theta(j), L.np, L.np) = sqrt_k.asDiagonal();
    }
    return true;
  }
};

Eigen::Matrix3d stiffness_scaling(double length) { return Eigen::Vector3d(1, 1, 1 / length).asDiagonal(); }

const double kSqrt2 = std::sqrt(2.0);

// The Cholesky factor of the compliance, refused where C is not positive
// definite: there the equilibrium is unstable (or C is singular) and a
// stiffness objective would lead the optimiser off into unstable states,
// where the compliance goes negative and keeps "improving". The test is the
// factorisation itself (every pivot > 0), so that max-stiffness's
// least-squares form, which needs the factor, refuses exactly where its
// value does.
bool positive_compliance(const Eigen::Matrix3d& C, Eigen::LLT<Eigen::Matrix3d>* llt) {
  llt->compute(C);
  return llt->info() == Eigen::Success;
}

// K = C^-1 for a positive definite C; false where the objectives refuse.
bool stiffness_of(const Eigen::Matrix3d& C, Eigen::Matrix3d* K) {
  Eigen::LLT<Eigen::Matrix3d> llt;
  if (!positive_compliance(C, &llt)) return false;
  Eigen::FullPivLU<Eigen::Matrix3d> lu(C);
  if (!lu.isInvertible()) return false;
  *K = lu.inverse();
  return true;
}

}  // namespace

StiffnessMismatch stiffness_mismatch(const Eigen::Matrix3d& K, const Eigen::Matrix3d& target) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> t(0.5 * (target + target.transpose()));
  const Eigen::Matrix3d T =
      t.eigenvectors() * t.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal() * t.eigenvectors().transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> e(T * (0.5 * (K + K.transpose())) * T);
  StiffnessMismatch m;
  m.relative_errors = e.eigenvalues().array() - 1.0;
  m.directions = T * e.eigenvectors();
  m.directions.colwise().normalize();
  return m;
}

namespace {

class TargetStiffnessObjective final : public InverseObjective {
 public:
  TargetStiffnessObjective(const Eigen::Matrix3d& target, double tolerance) : tolerance_(tolerance) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(0.5 * (target + target.transpose()));
    T_ = eig.eigenvectors() * eig.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  }
  std::string name() const override { return "target-stiffness"; }
  bool uses_stiffness() const override { return true; }
  bool states_request() const override { return true; }
  bool met(double value, std::string* why) const override {
    if (value <= tolerance_ * tolerance_) return true;
    if (why) {
      std::ostringstream os;
      os << "the target stiffness is not attainable here: the best relative error is " << std::sqrt(value)
         << " (tolerance " << tolerance_ << ")";
      *why = os.str();
    }
    return false;
  }
  bool evaluate(const InverseEquilibrium& p, const Eigen::VectorXd& y, double* v, Eigen::VectorXd* g) const override {
    Eigen::Matrix3d C, K;
    // df/dK = 2 T E T; dK = -K dC K, so df/dC = -K^T (df/dK) K^T.
    const ComplianceWeight weight = [this, &K](const Eigen::Matrix3d& C_y, Eigen::Matrix3d* G) {
      if (!stiffness_of(C_y, &K)) return false;
      *G = -K.transpose() * (2.0 * T_ * (T_ * K * T_ - Eigen::Matrix3d::Identity()) * T_) * K.transpose();
      return true;
    };
    if (g) {
      if (!compliance_sensitivity(p, y, &C, weight, g)) return false;
    } else if (!compliance_sensitivity(p, y, &C, nullptr, nullptr) || !stiffness_of(C, &K)) {
      return false;
    }
    *v = (T_ * K * T_ - Eigen::Matrix3d::Identity()).squaredNorm();
    return true;
  }
  bool value_at_compliance(const Eigen::Matrix3d& C, double* v) const override {
    Eigen::LLT<Eigen::Matrix3d> llt(0.5 * (C + C.transpose()));
    if (llt.info() != Eigen::Success) return false;
    const Eigen::Matrix3d K = llt.solve(Eigen::Matrix3d::Identity());
    *v = (T_ * K * T_ - Eigen::Matrix3d::Identity()).squaredNorm();
    return std::isfinite(*v);
  }
  bool rank_at_compliance(const Eigen::Matrix3d& C, double* rank) const override {
    Eigen::LLT<Eigen::Matrix3d> llt(0.5 * (C + C.transpose()));
    if (llt.info() != Eigen::Success) return false;
    const Eigen::Matrix3d K = llt.solve(Eigen::Matrix3d::Identity());
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> e(T_ * (0.5 * (K + K.transpose())) * T_, Eigen::EigenvaluesOnly);
    *rank = e.eigenvalues().array().log().square().sum();
    return std::isfinite(*rank);
  }
  ObjectiveForms forms() const override { return kValueAndGradient | kLeastSquares; }
  int num_residuals(const InverseLayout&) const override { return 9; }
  // r = sqrt(2) vec(T K T - I); d r_ab = -sqrt(2) (T K dC K T)_ab, i.e.
  // vec(dr) = -sqrt(2) ((K T)^T kron (T K)) vec(dC).
  bool residuals(const InverseEquilibrium& p, const Eigen::VectorXd& y, Eigen::VectorXd* r,
                 Eigen::MatrixXd* J) const override {
    Eigen::Matrix3d C, K;
    Eigen::MatrixXd D;
    if (!compliance_jacobian(p, y, &C, J ? &D : nullptr) || !stiffness_of(C, &K)) return false;
    r->resize(9);
    Eigen::Map<Eigen::Matrix3d>(r->data()) = kSqrt2 * (T_ * K * T_ - Eigen::Matrix3d::Identity());
    if (J) {
      const Eigen::Matrix3d P = T_ * K, Q = K * T_;
      Eigen::Matrix<double, 9, 9> A;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
          for (int c = 0; c < 3; ++c)
            for (int d = 0; d < 3; ++d) A(a + 3 * b, c + 3 * d) = -kSqrt2 * P(a, c) * Q(d, b);
      J->noalias() = A * D;
    }
    return true;
  }

 private:
  Eigen::Matrix3d T_;  // K_t^-1/2
  double tolerance_;
};

class MaxStiffnessObjective final : public InverseObjective {
 public:
  MaxStiffnessObjective(const Eigen::Vector3d& d, double length) {
    // C~ = S^-1 C S^-1; d~^T C~ d~ = (S^-1 d~)^T C (S^-1 d~).
    const Eigen::Vector3d scaled(d(0), d(1), length * d(2));
    e_ = stiffness_scaling(length).inverse() * scaled.normalized();
  }
  std::string name() const override { return "max-stiffness"; }
  bool uses_stiffness() const override { return true; }
  bool evaluate(const InverseEquilibrium& p, const Eigen::VectorXd& y, double* v, Eigen::VectorXd* g) const override {
    Eigen::Matrix3d C;
    Eigen::LLT<Eigen::Matrix3d> llt;
    // Refused before the gradient where C is not positive definite.
    const ComplianceWeight weight = [this, &llt](const Eigen::Matrix3d& C_y, Eigen::Matrix3d* G) {
      if (!positive_compliance(C_y, &llt)) return false;
      *G = e_ * e_.transpose();
      return true;
    };
    if (g ? !compliance_sensitivity(p, y, &C, weight, g)
          : !compliance_sensitivity(p, y, &C, nullptr, nullptr) || !positive_compliance(C, &llt))
      return false;
    *v = e_.dot(C * e_);
    return true;
  }
  bool value_at_compliance(const Eigen::Matrix3d& C, double* v) const override {
    Eigen::LLT<Eigen::Matrix3d> llt(0.5 * (C + C.transpose()));
    if (llt.info() != Eigen::Success) return false;
    *v = e_.dot(C * e_);
    return std::isfinite(*v);
  }
  ObjectiveForms forms() const override { return kValueAndGradient | kLeastSquares; }
  int num_residuals(const InverseLayout&) const override { return 3; }
  // C = L L^T, r = sqrt(2) L^T e; dL = L Phi(L^-1 dC L^-T) (Phi: the lower
  // triangle, half the diagonal), so dr = sqrt(2) Phi(L^-1 dC L^-T)^T L^T e.
  bool residuals(const InverseEquilibrium& p, const Eigen::VectorXd& y, Eigen::VectorXd* r,
                 Eigen::MatrixXd* J) const override {
    Eigen::Matrix3d C;
    Eigen::MatrixXd D;
    Eigen::LLT<Eigen::Matrix3d> llt;
    if (!compliance_jacobian(p, y, &C, J ? &D : nullptr) || !positive_compliance(C, &llt)) return false;
    const Eigen::Matrix3d L = llt.matrixL();
    const Eigen::Vector3d w = L.transpose() * e_;
    *r = kSqrt2 * w;
    if (J) {
      const Eigen::Matrix3d L_inv = L.triangularView<Eigen::Lower>().solve(Eigen::Matrix3d::Identity());
      J->resize(3, D.cols());
      for (int k = 0; k < D.cols(); ++k) {
        const Eigen::Matrix3d X = L_inv * Eigen::Map<const Eigen::Matrix3d>(D.col(k).data()) * L_inv.transpose();
        Eigen::Matrix3d Phi = X.triangularView<Eigen::StrictlyLower>();
        Phi.diagonal() = 0.5 * X.diagonal();
        J->col(k) = kSqrt2 * Phi.transpose() * w;
      }
    }
    return true;
  }

 private:
  Eigen::Vector3d e_;
};

}  // namespace

std::unique_ptr<InverseObjective> make_nearest_objective(const Inputs& reference, double length) {
  return std::make_unique<NearestObjective>(reference, length);
}
std::unique_ptr<InverseObjective> make_min_energy_objective() { return std::make_unique<MinEnergyObjective>(); }
std::unique_ptr<InverseObjective> make_target_stiffness_objective(const Eigen::Matrix3d& target, double tolerance) {
  return std::make_unique<TargetStiffnessObjective>(target, tolerance);
}
std::unique_ptr<InverseObjective> make_max_stiffness_objective(const Eigen::Vector3d& direction, double length) {
  return std::make_unique<MaxStiffnessObjective>(direction, length);
}

std::vector<std::string> objective_names() { return {"nearest", "min-energy", "target-stiffness", "max-stiffness"}; }

std::unique_ptr<InverseObjective> make_objective(const std::string& name, const Model& model,
                                                 const ObjectiveArguments& a) {
  const auto refuse_other = [&](bool given, const char* what, const char* owner) {
    if (given && name != owner)
      throw std::invalid_argument(std::string("the ") + what + " goes with the objective '" + owner + "', not '" +
                                  name + "'");
  };
  refuse_other(a.target.has_value(), "target stiffness", "target-stiffness");
  refuse_other(a.direction.has_value(), "direction", "max-stiffness");
  const double length = characteristic_length(model);
  if (name == "nearest") {
    if (!a.reference) throw std::invalid_argument("the objective 'nearest' needs reference inputs");
    return make_nearest_objective(*a.reference, length);
  }
  if (name == "min-energy") return make_min_energy_objective();
  if (name == "target-stiffness") {
    if (!a.target) throw std::invalid_argument("the objective 'target-stiffness' needs a target stiffness");
    const Eigen::Matrix3d& K = *a.target;
    if (!K.allFinite()) throw std::invalid_argument("the target stiffness is not finite");
    if ((K - K.transpose()).norm() > 1e-9 * K.norm())
      throw std::invalid_argument("the target stiffness must be symmetric (a stiffness is)");
    if (Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(K).eigenvalues().minCoeff() <= 0)
      throw std::invalid_argument("the target stiffness must be positive definite (a stable stiffness is)");
    if (!(a.stiffness_tolerance > 0)) {
      std::ostringstream os;
      os << "the stiffness tolerance must be > 0 (got " << a.stiffness_tolerance << ")";
      throw std::invalid_argument(os.str());
    }
    return make_target_stiffness_objective(K, a.stiffness_tolerance);
  }
  if (name == "max-stiffness") {
    if (!a.direction) throw std::invalid_argument("the objective 'max-stiffness' needs a direction");
    if (!a.direction->allFinite() || a.direction->norm() == 0)
      throw std::invalid_argument("the direction must be finite and not zero");
    return make_max_stiffness_objective(*a.direction, length);
  }
  std::string known;
  for (const auto& n : objective_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown objective '" + name + "' (known: " + known + ")");
}

}  // namespace ppcm
