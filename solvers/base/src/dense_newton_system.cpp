#include "ppcm/solvers/dense_newton_system.hpp"

#include "ppcm/solvers/equilibrated_solve.hpp"

namespace ppcm {

struct DenseNewtonSystem::Solver : EquilibratedSolve<Eigen::MatrixXd> {};

DenseNewtonSystem::DenseNewtonSystem(Residual& residual, double singular_rcond)
    : residual_(residual), singular_rcond_(singular_rcond), solver_(std::make_unique<Solver>()) {}
DenseNewtonSystem::~DenseNewtonSystem() = default;

bool DenseNewtonSystem::step(const Eigen::VectorXd& x, const Eigen::VectorXd& r, Eigen::VectorXd* dx,
                             NewtonStep* info) {
  if (residual_.num_residuals() != residual_.num_unknowns()) return false;
  if (!residual_.evaluate(x, &scratch_, &J_) || !J_.allFinite()) return false;
  solver_->solve(J_, -r, singular_rcond_, dx, info);
  return true;
}

}  // namespace ppcm
