#include "ppcm/problems/inverse_objectives.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "ppcm/problems/compliance_sensitivity.hpp"

namespace ppcm {

double characteristic_length(const Model& m) {
  double l = 0;
  for (const auto& s : m.strips) l += s.length / kNumLimbs;
  return l;
}

NearestObjective::NearestObjective(const Inputs& reference, double length) : reference_(reference) {
  for (int i = 0; i < 6; ++i) weights_(i) = i % 2 == 0 ? 1.0 / (length * length) : 1.0;
}

bool NearestObjective::evaluate(const InverseEquilibrium& p, const Eigen::VectorXd& y, double* v,
                                Eigen::VectorXd* g) const {
  const Inputs d = y.head<6>() - reference_;
  *v = 0.5 * d.dot(weights_.cwiseProduct(d));
  if (g) {
    g->setZero(p.layout().size());
    g->head<6>() = weights_.cwiseProduct(d);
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
};

Eigen::Matrix3d stiffness_scaling(double length) { return Eigen::Vector3d(1, 1, 1 / length).asDiagonal(); }

// The compliance at y, refused where it is not positive definite: there the
// equilibrium is unstable (or C is singular) and a stiffness objective would
// lead the optimiser off into unstable states, where the compliance goes
// negative and keeps "improving".
bool positive_compliance(const InverseEquilibrium& p, const Eigen::VectorXd& y, Eigen::Matrix3d* C) {
  if (!compliance_sensitivity(p, y, C, nullptr, nullptr)) return false;
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(0.5 * (*C + C->transpose()), Eigen::EigenvaluesOnly)
             .eigenvalues()
             .minCoeff() > 0;
}

class TargetStiffnessObjective final : public InverseObjective {
 public:
  explicit TargetStiffnessObjective(const Eigen::Matrix3d& target) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(0.5 * (target + target.transpose()));
    T_ = eig.eigenvectors() * eig.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  }
  std::string name() const override { return "target-stiffness"; }
  bool uses_stiffness() const override { return true; }
  bool evaluate(const InverseEquilibrium& p, const Eigen::VectorXd& y, double* v, Eigen::VectorXd* g) const override {
    Eigen::Matrix3d C;
    if (!positive_compliance(p, y, &C)) return false;
    Eigen::FullPivLU<Eigen::Matrix3d> lu(C);
    if (!lu.isInvertible()) return false;
    const Eigen::Matrix3d K = lu.inverse();
    const Eigen::Matrix3d E = T_ * K * T_ - Eigen::Matrix3d::Identity();
    *v = E.squaredNorm();
    if (g) {
      // df/dK = 2 T E T; dK = -K dC K, so df/dC = -K^T (df/dK) K^T.
      const Eigen::Matrix3d dK = 2.0 * T_ * E * T_;
      const Eigen::Matrix3d G = -K.transpose() * dK * K.transpose();
      compliance_sensitivity(p, y, &C, &G, g);
    }
    return true;
  }

 private:
  Eigen::Matrix3d T_;  // K_t^-1/2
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
    const Eigen::Matrix3d G = e_ * e_.transpose();
    if (!positive_compliance(p, y, &C)) return false;
    if (g && !compliance_sensitivity(p, y, &C, &G, g)) return false;
    *v = e_.dot(C * e_);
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
std::unique_ptr<InverseObjective> make_target_stiffness_objective(const Eigen::Matrix3d& target) {
  return std::make_unique<TargetStiffnessObjective>(target);
}
std::unique_ptr<InverseObjective> make_max_stiffness_objective(const Eigen::Vector3d& direction, double length) {
  return std::make_unique<MaxStiffnessObjective>(direction, length);
}

}  // namespace ppcm
