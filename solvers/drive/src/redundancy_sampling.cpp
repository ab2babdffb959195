#include "ppcm/solvers/redundancy_sampling.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <list>
#include <mutex>
#include <random>
#include <sstream>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include "chart_walker.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/core/limb_kinematics.hpp"
#include "ppcm/core/model_json.hpp"
#include "ppcm/problems/start_guess.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"

namespace ppcm {

namespace {

using Clock = std::chrono::steady_clock;

using drive_detail::ChartWalker;
// Two points in one cell of the inputs are one place of one sheet when the
// middles of their strips are within this many cell sizes (in strip
// lengths) of each other: a step of the walk moves them by about one; another
// equilibrium at the same inputs bows a strip another way. (Not the
// wrenches: a self-stress of near-straight strips changes them at no change
// of shape.)
constexpr double kSameShape = 1.0;

// The cell of the inputs on a grid of spacing h in the input metric.
using Cell = Eigen::Matrix<int, 6, 1>;
struct CellHash {
  size_t operator()(const Cell& c) const {
    size_t h = 0;
    for (int i = 0; i < 6; ++i) h = h * 1000003u + std::hash<int>()(c(i));
    return h;
  }
};
struct CellEqual {
  bool operator()(const Cell& a, const Cell& b) const { return a == b; }
};

// Wrenches of beam-theory shapes from the home inputs to the clamps, bowed
// each way (start_guess.hpp) at three amplitudes: each strip's tip wrench
// fitted by least squares to its joint equations K theta = J^T F. They land
// on the sheets of buckled strips, which random wrenches seldom reach.
std::vector<ChartWrenches> bowed_seeds(const std::shared_ptr<const Manipulator>& manipulator, const Pose& pose,
                                       const Wrench& load) {
  const ForwardEquilibrium at_home(manipulator, straight_configuration(manipulator->model).inputs, load);
  const ForwardLayout L = at_home.layout();
  std::vector<ChartWrenches> out;
  LimbKinematics kin;
  for (double amplitude : {0.3, 0.6, 1.2})
    for (const auto& bow : kBowPatterns) {
      Eigen::VectorXd x = guess_state(at_home, pose);
      add_bow(at_home, bow, &x, amplitude);
      Eigen::Matrix<double, 9, 1> F;
      for (int j = 0; j < kNumLimbs; ++j) {
        const LimbChain& chain = at_home.chain(j);
        Eigen::VectorXd joints(chain.num_joints());
        joints << at_home.inputs().segment<2>(2 * j), x.segment(L.theta(j), L.np);
        kin.resize(chain.num_joints());
        limb_forward_kinematics(chain, joints, &kin);
        const Eigen::MatrixXd Jt = kin.spatial_jacobian.rightCols(L.np).transpose();
        const Eigen::VectorXd tau = chain.passive_stiffness.cwiseProduct(x.segment(L.theta(j), L.np));
        F.segment<3>(3 * j) = Jt.colPivHouseholderQr().solve(tau);
      }
      if (F.allFinite()) out.push_back(F.head<6>());
    }
  return out;
}

}  // namespace

bool RedundancySamplingOptions::validate(std::string* why) const {
  std::ostringstream os;
  if (!(step > 1e-3 && step <= 1.0)) os << "step must be in (0.001, 1], got " << step;
  else if (random_seeds < 0) os << "random_seeds must be >= 0, got " << random_seeds;
  else if (!(seed_range > 0 && std::isfinite(seed_range))) os << "seed_range must be positive, got " << seed_range;
  else if (stressed_seeds < 0) os << "stressed_seeds must be >= 0, got " << stressed_seeds;
  else if (stressed_seeds > 0 && !(stressed_range >= seed_range && std::isfinite(stressed_range)))
    os << "stressed_range must be at least seed_range (" << seed_range << "), got " << stressed_range;
  else if (max_nodes < 1) os << "max_nodes must be >= 1, got " << max_nodes;
  else if (!(limit_margin >= 0 && std::isfinite(limit_margin))) os << "limit_margin must be >= 0, got " << limit_margin;
  else return true;
  *why = os.str();
  return false;
}

RedundancySampling sample_redundancy(const std::shared_ptr<const Manipulator>& manipulator, const Pose& pose,
                                     const Wrench& load, const RedundancySamplingOptions& options,
                                     const std::vector<Eigen::VectorXd>& known, const Deadline& deadline) {
  if (std::string why; !options.validate(&why)) throw std::invalid_argument(why);
  const auto t0 = Clock::now();
  const Model& model = manipulator->model;
  const double length = manipulator->characteristic_length;
  const WrenchChart chart(manipulator, pose, load);
  ChartWalker walker(chart);
  RedundancySampling out;

  const double h = options.step;
  // The margin in m, and as an angle over a strip length.
  const auto within_limits = [&](const Inputs& u, double margin) {
    return inputs_within_limits(model, u, margin, margin / length);
  };
  const auto cell_of = [&](const Inputs& u) {
    return Cell((scaled_inputs(u, length) / h).array().floor().cast<int>());
  };

  // Seeds: z on the solution set.
  std::vector<ChartWrenches> seeds;
  const auto out_of_time = [&] {
    if (!deadline.passed()) return false;
    out.complete = false;
    return true;
  };
  for (const Eigen::VectorXd& y : known) {
    if (out_of_time()) break;
    ChartWrenches z = chart.wrenches_of(y);  // on the rails at its own pose, perhaps not at this one
    if (walker.project(&z, 30)) seeds.push_back(z);
  }
  for (const ChartWrenches& z0 : options.walk ? bowed_seeds(manipulator, pose, load) : std::vector<ChartWrenches>{}) {
    if (out_of_time()) break;
    ChartWrenches z = z0;
    if (walker.project(&z, 30)) seeds.push_back(z);
  }
  std::mt19937 rng(options.seed);
  std::uniform_real_distribution<double> uniform(-options.seed_range, options.seed_range);
  // Stressed seeds: two strips pushing against each other through the
  // platform (kinked, drives passed) carry opposite tip wrenches of tens of
  // EI/L^2, which cancel there and leave the third strip's wrench as it was.
  // A random self-stress of one pair, log-uniform in size from seed_range
  // to stressed_range, on top of a random seed.
  // (Its range is only checked when there are stressed seeds: never below 0.)
  std::uniform_real_distribution<double> log_spread(
      0.0, std::max(0.0, std::log(options.stressed_range / options.seed_range)));
  std::uniform_int_distribution<int> pair(0, 2);
  for (int s = 0; s < options.random_seeds + options.stressed_seeds && !out_of_time(); ++s) {
    ChartWrenches z;
    for (int i = 0; i < 6; ++i) z(i) = uniform(rng) * chart.wrench_scale()(i);
    // Moments about the world origin from tip moments.
    for (int j = 0; j < 2; ++j) z(3 * j + 2) += se2::cross(clamp_frame(model, j, pose).t, z.segment<2>(3 * j));
    if (s >= options.random_seeds) {  // spatial, so that the pair cancels exactly
      const double spread = std::exp(log_spread(rng));
      Eigen::Vector3d stress;
      for (int i = 0; i < 3; ++i) stress(i) = spread * uniform(rng) * chart.wrench_scale()(i);
      const int p = pair(rng);  // 0: strips 1-2, 1: strips 1-3, 2: strips 2-3 (F_3 is implicit)
      if (p != 2) z.head<3>() += stress;
      if (p == 0) z.tail<3>() -= stress;
      if (p == 2) z.tail<3>() += stress;
    }
    // A stressed seed that is to land does so in a few iterations; most do
    // not, and 30 iterations each cost the quick search ~15 % (the study).
    if (walker.project(&z, s < options.random_seeds ? 30 : 12)) seeds.push_back(z);
  }
  out.seeds_on_rails = int(seeds.size());

  // Breadth-first walks along the solution set from every seed: steps of h
  // in the inputs along three orthonormal directions, each projected back.
  // A point whose cell already holds one with nearly the same wrenches is
  // a place walked before (the same sheet); another sheet over the same
  // inputs (another equilibrium at those inputs) has other wrenches.
  struct Found {
    ChartWrenches z;
    Inputs inputs;
    Eigen::Matrix<double, 2, 3> middles;
  };
  std::vector<Found> found;
  std::unordered_map<Cell, std::vector<int>, CellHash, CellEqual> in_cell;
  const auto middles_of = [](const ChartPoint& p) {
    Eigen::Matrix<double, 2, 3> m;
    for (int j = 0; j < 3; ++j) m.col(j) = p.limbs[j].middle;
    return m;
  };
  const auto seen = [&](const Cell& c, const Eigen::Matrix<double, 2, 3>& middles) {
    auto it = in_cell.find(c);
    if (it == in_cell.end()) return false;
    for (int i : it->second)
      if ((found[i].middles - middles).lpNorm<Eigen::Infinity>() < kSameShape * h * length) return true;
    return false;
  };
  // A step predicted (to first order) to land in a cell that already holds
  // this shape is not projected: most of a walk's steps go back.
  // Each step asks the inputs to move by `step` along one of three
  // orthonormal directions (walker.move_inputs); a step predicted to land
  // in a cell that already holds this shape is not taken: most of a walk's
  // steps would go back.
  struct Step {
    ChartWrenches from;
    Eigen::Matrix<double, 6, 1> du;  // input metric
  };
  std::deque<Step> queue;
  for (const ChartWrenches& z : seeds) queue.push_back({z, Eigen::Matrix<double, 6, 1>::Zero()});
  const auto to_inputs = [&](const Eigen::Matrix<double, 6, 1>& m) { return unscaled_inputs(m, length); };
  while (!queue.empty() && out.node_solves < options.max_nodes && !out_of_time()) {
    const Step step = queue.front();
    queue.pop_front();
    ++out.node_solves;
    ChartWrenches z = step.from;
    if (!walker.move_inputs(&z, step.du, 0.25 * h)) continue;
    ++out.nodes_converged;
    const Inputs u = walker.point().inputs;
    const Cell c = cell_of(u);
    const Eigen::Matrix<double, 2, 3> middles = middles_of(walker.point());
    if (seen(c, middles)) continue;
    in_cell[c].push_back(int(found.size()));
    found.push_back({z, u, middles});
    if (!options.walk || !within_limits(u, options.limit_margin)) continue;
    const Eigen::Matrix<double, 6, 3> directions = walker.input_directions();
    for (int k = 0; k < 3; ++k)
      for (int sign : {-1, 1}) {
        const Eigen::Matrix<double, 6, 1> du = sign * h * directions.col(k);
        if (!seen(cell_of(u + to_inputs(du)), middles)) queue.push_back({z, du});
      }
  }

  // Samples: the points within the limits, with the chart's compliance.
  ChartPoint point = chart.make_point();
  for (const Found& f : found) {
    if (!within_limits(f.inputs, 0.0)) continue;
    chart.shoot(f.z, true, &point);
    RedundancySample s;
    s.z = f.z;
    s.y = chart.inverse_unknowns(f.z, point);
    if (chart.compliance(point, &s.compliance)) {
      const Eigen::Matrix3d C = 0.5 * (s.compliance + s.compliance.transpose());
      Eigen::LLT<Eigen::Matrix3d> llt(C);
      if (llt.info() == Eigen::Success) s.stiffness = llt.solve(Eigen::Matrix3d::Identity());
    }
    out.samples.push_back(std::move(s));
  }
  out.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

// ---- the cache ----

namespace {

struct CacheEntry {
  std::string model_key;  // model, load and options
  Pose pose;
  std::shared_ptr<const RedundancySampling> sampling;
};

std::string cache_key(const Model& model, const Wrench& load, const RedundancySamplingOptions& o) {
  std::ostringstream os;
  os.precision(17);
  os << model_to_json(model).dump() << '|' << load.transpose() << '|' << o.step << ',' << o.random_seeds << ','
     << o.seed_range << ',' << o.stressed_seeds << ',' << o.stressed_range << ',' << o.max_nodes << ',' << o.seed << ',' << o.limit_margin;
  return os.str();
}

std::mutex cache_mutex;
std::list<CacheEntry> cache;  // most recently used first

}  // namespace

std::shared_ptr<const RedundancySampling> cached_redundancy(const std::shared_ptr<const Manipulator>& manipulator,
                                                            const Pose& pose, const Wrench& load,
                                                            const RedundancySamplingOptions& options,
                                                            const std::vector<Eigen::VectorXd>& known,
                                                            const Deadline& deadline) {
  const std::string key = cache_key(manipulator->model, load, options);
  const double L = manipulator->characteristic_length;
  std::shared_ptr<const RedundancySampling> nearby;
  {
    std::lock_guard<std::mutex> lock(cache_mutex);
    for (auto it = cache.begin(); it != cache.end(); ++it) {
      if (it->model_key != key) continue;
      if (it->pose == pose) {
        cache.splice(cache.begin(), cache, it);
        return cache.front().sampling;
      }
      const Pose d = it->pose - pose;
      if (!nearby && d.head<2>().lpNorm<Eigen::Infinity>() <= 0.02 * L && std::abs(d(2)) <= 0.05)
        nearby = it->sampling;
    }
  }
  RedundancySampling fresh;
  if (nearby) {
    std::vector<Eigen::VectorXd> seeds = known;
    for (const RedundancySample& s : nearby->samples) seeds.push_back(s.y);
    RedundancySamplingOptions reuse = options;
    reuse.random_seeds = 0;
    reuse.stressed_seeds = 0;
    reuse.walk = false;
    fresh = sample_redundancy(manipulator, pose, load, reuse, seeds, deadline);
    fresh.reused = true;
  } else {
    fresh = sample_redundancy(manipulator, pose, load, options, known, deadline);
  }
  auto shared = std::make_shared<const RedundancySampling>(std::move(fresh));
  if (!shared->complete) return shared;
  std::lock_guard<std::mutex> lock(cache_mutex);
  cache.push_front({key, pose, shared});
  if (int(cache.size()) > kRedundancyCacheCapacity) cache.pop_back();
  return shared;
}

void clear_redundancy_cache() {
  std::lock_guard<std::mutex> lock(cache_mutex);
  cache.clear();
}

}  // namespace ppcm
