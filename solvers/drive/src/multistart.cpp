#include "ppcm/solvers/multistart.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "ppcm/problems/equilibrium_analysis.hpp"

namespace ppcm {

bool MultistartOptions::validate(std::string* why) const {
  std::ostringstream os;
  if (samples < 0) os << "samples must be >= 0 (got " << samples << ")";
  else if (walk_iterations < 1) os << "walk_iterations must be >= 1 (got " << walk_iterations << ")";
  else if (!(cluster_radius >= 0)) os << "cluster_radius must be >= 0 (got " << cluster_radius << ")";
  else if (max_local_runs < 0) os << "max_local_runs must be >= 0 (got " << max_local_runs << ")";
  if (os.str().empty()) return true;
  if (why) *why = os.str();
  return false;
}

namespace {

using Clock = std::chrono::steady_clock;

// The k-th point (k >= 1) of the Halton sequence in [0, 1)^7: deterministic
// and evenly spread, also for few samples.
Eigen::Matrix<double, 7, 1> halton_point(unsigned k) {
  static constexpr unsigned kBases[7] = {2, 3, 5, 7, 11, 13, 17};
  Eigen::Matrix<double, 7, 1> h;
  for (int d = 0; d < 7; ++d) {
    double f = 1.0, v = 0.0;
    for (unsigned i = k; i > 0; i /= kBases[d]) {
      f /= kBases[d];
      v += f * (i % kBases[d]);
    }
    h(d) = v;
  }
  return h;
}

bool stable_at(const InverseEquilibrium& problem, const Eigen::VectorXd& y) {
  return analyze_inverse_point(problem, y).stable;
}

class MultistartInverse final : public InverseBackend {
 public:
  MultistartInverse(std::string name, std::unique_ptr<InverseBackend> local, std::unique_ptr<InverseBackend> walker,
                    const InverseBackendOptions& options, const MultistartOptions& global)
      : InverseBackend(options), name_(std::move(name)), local_(std::move(local)), walker_(std::move(walker)),
        global_(global) {}
  std::string name() const override { return name_; }
  ObjectiveForms required_forms() const override { return local_->required_forms(); }

 protected:
  SolveReport run(const InverseEquilibrium& problem, const InverseObjective& objective, Eigen::VectorXd* y,
                  SolveGuard& finish) override;

 private:
  std::string name_;
  std::unique_ptr<InverseBackend> local_, walker_;
  MultistartOptions global_;
};

SolveReport MultistartInverse::run(const InverseEquilibrium& problem, const InverseObjective& objective,
                                    Eigen::VectorXd* y, SolveGuard& finish) {
  SolveReport& rep = finish.report();
  if (std::string why; !global_.validate(&why)) return finish(SolveStatus::kInvalidOptions, why);

  // The winner: converged and stable before converged (unstable) before
  // merely feasible; then the lowest objective.
  struct Candidate {
    int rank = -1;  // 2 converged and stable, 1 converged, 0 feasible
    double value = HUGE_VAL;
    Eigen::VectorXd y;
    SolveReport report;
    int start = -1;  // 0 the incoming point, k the k-th sample
  } best;
  int evaluations = 0, runs = 0, converged = 0;
  auto polish = [&](Eigen::VectorXd start, int index) {
    double value = HUGE_VAL;
    SolveReport local = local_->solve(problem, objective, &start);
    if (!start.allFinite() || !objective.evaluate(problem, start, &value, nullptr)) value = HUGE_VAL;
    ++runs;
    evaluations += local.iterations;
    if (local.converged()) ++converged;
    if (!(local.residual_inf <= options_.constraint_tolerance) || !std::isfinite(value)) return;
    int rank = local.converged() ? 1 : 0;
    // The stability analysis only where it could change the winner.
    if (rank == 1 && (best.rank < 2 || value < best.value) && stable_at(problem, start)) rank = 2;
    if (rank > best.rank || (rank == best.rank && value < best.value)) {
      best.rank = rank;
      best.value = value;
      best.y = std::move(start);
      best.report = std::move(local);
      best.start = index;
    }
  };

  // Start 0: the incoming point, as the local backend takes it.
  const Eigen::VectorXd y_in = *y;
  polish(y_in, 0);
  if (options_.stop_when_feasible && best.rank >= 0) {
    *y = best.y;
    rep.iterations = evaluations;
    rep.residual_inf = best.report.residual_inf;
    return finish(SolveStatus::kConverged, "feasible");
  }

  // Seeds: feasible, stable points within the limits, reached by walking
  // along the solution set from the incoming point towards sampled inputs.
  // A sample is a Halton point of the limits' box drawn towards the
  // incoming inputs by a sampled fraction t in (0, 1]: the box alone would
  // put nearly every seed on the edge of the reachable set (most of the box
  // is out of reach at a given pose). A walk stopped by its iteration cap
  // still ends on the solution set, which is all a seed needs.
  Eigen::VectorXd lower, upper;
  problem.bounds(&lower, &upper);
  const Inputs u_lo = lower.head<6>(), u_hi = upper.head<6>(), u_in = y_in.head<6>();
  const double length = characteristic_length(problem.model());
  struct Seed {
    double value;
    Eigen::VectorXd y;
    int index;
  };
  std::vector<Seed> seeds;
  for (int k = 1; k <= global_.samples; ++k) {
    const Eigen::Matrix<double, 7, 1> h = halton_point(global_.seed + static_cast<unsigned>(k));
    const Inputs corner = u_lo + (u_hi - u_lo).cwiseProduct(h.head<6>());
    const NearestObjective towards(u_in + (1.0 - h(6)) * (corner - u_in), length);
    Eigen::VectorXd start = y_in;
    const SolveReport walk = walker_->solve(problem, towards, &start);
    double value = HUGE_VAL;
    if (!(walk.residual_inf <= options_.constraint_tolerance) || !start.allFinite() ||
        (start.head<6>().array() < u_lo.array()).any() || (start.head<6>().array() > u_hi.array()).any() ||
        !objective.evaluate(problem, start, &value, nullptr) || !std::isfinite(value) || !stable_at(problem, start))
      continue;
    seeds.push_back({value, std::move(start), k});
  }

  // Local searches as in MLSL: seeds by increasing objective, each polished
  // unless a better seed lies within cluster_radius (in the metric of
  // `nearest`) — it would most likely fall into the same basin.
  std::sort(seeds.begin(), seeds.end(), [](const Seed& a, const Seed& b) { return a.value < b.value; });
  const Inputs sqrtW = NearestObjective(u_in, length).weights().cwiseSqrt();
  const auto distance = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    return (a.head<6>() - b.head<6>()).cwiseProduct(sqrtW).norm();
  };
  int local_runs = 0;
  for (size_t i = 0; i < seeds.size() && local_runs < global_.max_local_runs; ++i) {
    bool clustered = false;
    for (size_t j = 0; j < i && !clustered; ++j) clustered = distance(seeds[j].y, seeds[i].y) < global_.cluster_radius;
    if (clustered) continue;
    ++local_runs;
    polish(seeds[i].y, seeds[i].index);
  }

  rep.iterations = evaluations;
  std::ostringstream os;
  os << runs << " local run" << (runs == 1 ? "" : "s") << " (the incoming point and " << local_runs << " of "
     << seeds.size() << " feasible, stable seeds from " << global_.samples << " samples), " << converged
     << " converged, " << evaluations << " objective evaluations; ";
  if (best.rank < 0) {
    os << "no feasible point within the limits was found";
    return finish(SolveStatus::kNoProgress, os.str());
  }
  *y = best.y;
  rep.residual_inf = best.report.residual_inf;
  rep.history = std::move(best.report.history);
  os << "best from " << (best.start == 0 ? "the incoming point" : "sample " + std::to_string(best.start))
     << ": objective " << best.value;
  if (best.rank == 2) {
    os << " (" << best.report.message << ")";
    return finish(SolveStatus::kConverged, os.str());
  }
  if (best.rank == 1) {
    os << ", but every optimum found is an unstable equilibrium";
    return finish(SolveStatus::kUnstable, os.str());
  }
  os << ", no run converged (" << best.report.message << ")";
  return finish(best.report.status, os.str());
}

}  // namespace

std::unique_ptr<InverseBackend> make_multistart_backend(std::string name, std::unique_ptr<InverseBackend> local,
                                                        std::unique_ptr<InverseBackend> walker,
                                                        const InverseBackendOptions& options,
                                                        const MultistartOptions& multistart) {
  return std::make_unique<MultistartInverse>(std::move(name), std::move(local), std::move(walker), options, multistart);
}

}  // namespace ppcm
