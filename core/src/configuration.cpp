#include "ppcm/core/configuration.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include <Eigen/SVD>

#include "ppcm/core/limb_chain.hpp"

namespace ppcm {

namespace {
std::string input_name(int index) {
  return (index % 2 == 0 ? "q" : "psi") + std::to_string(index / 2 + 1);
}
}  // namespace

void check_finite(const char* what, const Eigen::Ref<const Eigen::VectorXd>& v) {
  for (int i = 0; i < v.size(); ++i)
    if (!std::isfinite(v(i))) {
      std::ostringstream os;
      os << what << "[" << i << "] is not a finite number (got " << v(i) << ")";
      throw InputError(os.str());
    }
}

void check_inputs(const Model& model, const Inputs& u) {
  for (int i = 0; i < 6; ++i) {
    const Range& r = (i % 2 == 0) ? model.prismatic_limits : model.revolute_limits;
    std::ostringstream os;
    if (!std::isfinite(u(i))) {
      os << input_name(i) << " = " << u(i) << " is not a finite number";
      throw InputError(os.str());
    }
    if (!r.contains(u(i))) {
      os << input_name(i) << " = " << u(i) << " is outside the "
         << (i % 2 == 0 ? "prismatic" : "revolute") << " limits [" << r.min << ", " << r.max << "]";
      throw InputError(os.str());
    }
  }
}

bool inputs_within_limits(const Model& model, const Inputs& u, double prismatic_margin, double revolute_margin) {
  for (int i = 0; i < 6; ++i) {
    const bool prismatic = i % 2 == 0;
    const Range& r = prismatic ? model.prismatic_limits : model.revolute_limits;
    const double margin = prismatic ? prismatic_margin : revolute_margin;
    if (!(u(i) >= r.min - margin && u(i) <= r.max + margin)) return false;
  }
  return true;
}

Inputs scaled_inputs(const Inputs& u, double length) {
  Inputs m = u;
  for (int j = 0; j < kNumLimbs; ++j) m(2 * j) /= length;
  return m;
}

Inputs unscaled_inputs(const Inputs& scaled, double length) {
  Inputs u = scaled;
  for (int j = 0; j < kNumLimbs; ++j) u(2 * j) *= length;
  return u;
}

std::string limb_order(const Inputs& u) {
  std::array<int, kNumLimbs> idx{0, 1, 2};
  std::stable_sort(idx.begin(), idx.end(),
                   [&](int a, int b) { return prismatic_input(u, a) < prismatic_input(u, b); });
  return std::to_string(idx[0] + 1) + "-" + std::to_string(idx[1] + 1) + "-" + std::to_string(idx[2] + 1);
}

int bending_direction(const std::vector<se2::Vec2>& points) {
  if (points.size() < 3) return 0;
  // Arc-length midpoint of the polyline.
  std::vector<double> s(points.size(), 0.0);
  for (size_t i = 1; i < points.size(); ++i) s[i] = s[i - 1] + (points[i] - points[i - 1]).norm();
  const double half = 0.5 * s.back();
  size_t i = 1;
  while (i + 1 < points.size() && s[i] < half) ++i;
  const double seg = s[i] - s[i - 1];
  const double w = seg > 0 ? (half - s[i - 1]) / seg : 0.0;
  const se2::Vec2 mid = (1 - w) * points[i - 1] + w * points[i];
  const double c = se2::cross(points.back() - points.front(), mid - points.front());
  if (std::abs(c) < 1e-9 * s.back() * s.back()) return 0;
  return c > 0 ? 1 : -1;
}

std::array<double, 2> motor_angles(const DifferentialDrive& drive, double q, double psi) {
  // psi = R/(2r) (phi1 - phi2), q = R/2 (phi1 + phi2)
  const double R = drive.wheel_radius, r = drive.passive_radius;
  return {(q + r * psi) / R, (q - r * psi) / R};
}

namespace {
// The 1e-3 L of slack for axial stretching (and round-off).
constexpr double kReachSlack = 1e-3;
}  // namespace

bool pose_within_reach(const Model& m, const Pose& pose, std::string* why) {
  const se2::SE2 P{pose.head<2>(), pose(2)};
  for (int j = 0; j < kNumLimbs; ++j) {
    const se2::Vec2 clamp = se2::act(P, m.attachments[j]);
    const Rail& rail = m.rails[j];
    const double along = std::clamp((clamp - rail.origin).dot(rail.direction), m.prismatic_limits.min,
                                    m.prismatic_limits.max);
    const double distance = (clamp - rail.origin - along * rail.direction).norm();
    const double length = m.strips[j].length;
    if (!(distance <= length * (1 + kReachSlack))) {
      std::ostringstream os;
      os << "the pose is out of reach: the clamp of strip " << j + 1 << " is " << distance
         << " m from the nearest base position its rail allows, farther than the strip length " << length << " m";
      if (why) *why = os.str();
      return false;
    }
  }
  return true;
}

bool inputs_within_reach(const Model& m, const Inputs& u, std::string* why) {
  for (int i = 0; i < kNumLimbs; ++i) {
    for (int j = i + 1; j < kNumLimbs; ++j) {
      const se2::Vec2 bi = m.rails[i].origin + u(2 * i) * m.rails[i].direction;
      const se2::Vec2 bj = m.rails[j].origin + u(2 * j) * m.rails[j].direction;
      const double gap = (bi - bj).norm();
      const double span = (m.strips[i].length + m.strips[j].length) * (1 + kReachSlack) +
                          (m.attachments[i] - m.attachments[j]).norm();
      if (!(gap <= span)) {
        std::ostringstream os;
        os << "the inputs are out of reach: the bases of strips " << i + 1 << " and " << j + 1 << " are " << gap
           << " m apart, farther than their two lengths plus the distance between their clamps (" << span << " m)";
        if (why) *why = os.str();
        return false;
      }
    }
  }
  return true;
}

StraightConfiguration straight_configuration(const Model& model) {
  // Unknown pose; each strip straight from its clamp back along the clamp
  // tangent must start on its rail: cross(d_j, b_j - r_j) = 0.
  auto base = [&](const Pose& p, int j) {
    const se2::SE2 P{p.head<2>(), p(2)};
    const se2::Vec2 c = se2::act(P, model.attachments[j]);
    const double a = p(2) + M_PI / 2 + model.clamp_angles[j];
    return se2::Vec2(c - model.strips[j].length * se2::unit(a));
  };
  auto residual = [&](const Pose& p) {
    Eigen::Vector3d r;
    for (int j = 0; j < kNumLimbs; ++j)
      r(j) = se2::cross(model.rails[j].direction, base(p, j) - model.rails[j].origin);
    return r;
  };
  se2::Vec2 mean_origin = se2::Vec2::Zero(), mean_normal = se2::Vec2::Zero();
  double mean_length = 0;
  for (int j = 0; j < kNumLimbs; ++j) {
    mean_origin += model.rails[j].origin / kNumLimbs;
    mean_normal += se2::perp(model.rails[j].direction) / kNumLimbs;
    mean_length += model.strips[j].length / kNumLimbs;
  }
  if (mean_normal.norm() < 1e-9) throw std::runtime_error("the rails' normals cancel: no straight configuration");
  Pose p;
  p << mean_origin + mean_length * mean_normal.normalized(), 0.0;
  // Minimum-norm Gauss-Newton: the default rails leave x free.
  for (int it = 0; it < 50 && residual(p).norm() > 1e-14; ++it) {
    Eigen::Matrix3d J;
    const double h = 1e-7;
    for (int k = 0; k < 3; ++k) {
      Pose pp = p, pm = p;
      pp(k) += h;
      pm(k) -= h;
      J.col(k) = (residual(pp) - residual(pm)) / (2 * h);
    }
    p -= J.jacobiSvd(Eigen::ComputeFullU | Eigen::ComputeFullV).solve(residual(p));
  }
  if (!(residual(p).norm() < 1e-12))
    throw std::runtime_error("the rails admit no configuration with three straight strips");
  StraightConfiguration sc;
  sc.pose = p;
  for (int j = 0; j < kNumLimbs; ++j) {
    const Rail& r = model.rails[j];
    sc.inputs(2 * j) = r.direction.dot(base(p, j) - r.origin);
    const double a = p(2) + M_PI / 2 + model.clamp_angles[j];
    sc.inputs(2 * j + 1) = std::remainder(a - base_tangent_angle(r, 0.0), 2 * M_PI);
  }
  return sc;
}

}  // namespace ppcm
