// Between the two forms of the forward equilibrium: the residual form's
// state (theta, spatial wrenches F_j, pose) and the energy form's variables
// (theta, pose) with multipliers lambda_j (wrenches, moment about the tip).
// Both forms share the model, so a backend on either reports in the forward
// layout and is judged on the same residual.
#pragma once

#include <Eigen/Core>

#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/forward_equilibrium.hpp"

namespace ppcm {

using Multipliers = Eigen::Matrix<double, 9, 1>;

Eigen::VectorXd energy_variables(const ForwardEquilibrium& problem, const Eigen::VectorXd& forward_state);
Multipliers tip_multipliers(const ForwardEquilibrium& problem, const Eigen::VectorXd& forward_state);
Eigen::VectorXd forward_state(const ForwardEquilibrium& problem, const Eigen::VectorXd& energy_vars,
                              const Multipliers& lambda);

}  // namespace ppcm
