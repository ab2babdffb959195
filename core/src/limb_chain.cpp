#include "ppcm/core/limb_chain.hpp"

#include <cmath>

namespace ppcm {

using se2::Tangent;
using se2::Vec2;

namespace {
// Twist of a revolute joint whose axis passes through p (spatial frame).
Tangent revolute_twist(const Vec2& p) { return {p.y(), -p.x(), 1.0}; }
Tangent prismatic_twist(const Vec2& d) { return {d.x(), d.y(), 0.0}; }
}  // namespace

double base_tangent_angle(const Rail& rail, double psi) {
  return std::atan2(rail.direction.y(), rail.direction.x()) + M_PI / 2.0 + psi;
}

LimbChain make_limb_chain(const Model& model, int limb) {
  const StripProperties& strip = model.strips[limb];
  const Rail& rail = model.rails[limb];
  const Discretization& disc = model.discretization;
  const int n = disc.segments;
  const double l = strip.length / n;
  const double alpha0 = base_tangent_angle(rail, 0.0);
  const Vec2 e0 = se2::unit(alpha0);

  LimbChain c;
  c.segment_length = l;
  c.strip_length = strip.length;
  c.twists.push_back(prismatic_twist(rail.direction));
  c.types.push_back(JointType::kPrismatic);
  c.twists.push_back(revolute_twist(rail.origin));
  c.types.push_back(JointType::kRevolute);

  const int np = model.passive_joints_per_limb();
  c.passive_stiffness.resize(np);
  int k = 0;
  for (int i = 0; i < n; ++i) {
    // Joint i sits at the midpoint of segment i: half a segment from the base
    // to the first joint, a whole one between joints.
    const Vec2 p = rail.origin + (0.5 + i) * l * e0;
    c.twists.push_back(revolute_twist(p));
    c.types.push_back(JointType::kRevolute);
    c.passive_stiffness(k++) = strip.bending_stiffness() / l;
    if (disc.axial_compliance) {
      c.twists.push_back(prismatic_twist(e0));
      c.types.push_back(JointType::kPrismatic);
      c.passive_stiffness(k++) = strip.axial_stiffness() / l;
    }
  }
  c.tip_reference.t = rail.origin + strip.length * e0;
  c.tip_reference.angle = alpha0;
  return c;
}

}  // namespace ppcm
