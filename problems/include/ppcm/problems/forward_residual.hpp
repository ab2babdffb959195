// ForwardEquilibrium seen through the Residual interface, with its own
// workspace (so one instance per thread).
#pragma once

#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/problems/residual.hpp"

namespace ppcm {

class ForwardResidual final : public Residual {
 public:
  explicit ForwardResidual(const ForwardEquilibrium& problem) : problem_(problem), data_(problem.make_data()) {}
  int num_unknowns() const override { return problem_.layout().size(); }
  int num_residuals() const override { return problem_.layout().size(); }
  bool evaluate(const Eigen::VectorXd& x, Eigen::VectorXd* r, Eigen::MatrixXd* J) override {
    return problem_.evaluate(x, r, J, data_);
  }
  const ForwardData& data() const { return data_; }

 private:
  const ForwardEquilibrium& problem_;
  ForwardData data_;
};

}  // namespace ppcm
