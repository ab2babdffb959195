// Descriptors of a configuration: limb order and bending directions
// (docs/model.md §11), the differential drive (docs/model.md §10), the input limits, and
// the straight-strip configuration that continuation starts from.
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include "ppcm/core/model.hpp"
#include "ppcm/core/se2.hpp"

namespace ppcm {

// Inputs that cannot be used with a model; what() names the value.
struct InputError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// Throws InputError for a non-finite input or one outside the limits,
// e.g. "q2 = 0.3 is outside the prismatic limits [-0.2, 0.2]".
void check_inputs(const Model& model, const Inputs& u);
// The same test without a message, for the hot paths: every input within
// its limits widened by the margins [m, rad]; false for NaN.
bool inputs_within_limits(const Model& model, const Inputs& u, double prismatic_margin = 0.0,
                          double revolute_margin = 0.0);
void check_finite(const char* what, const Eigen::Ref<const Eigen::VectorXd>& v);

// Reach: necessary conditions for an equilibrium of inextensible strips
// (axial compliance stretches a strip by far less than the 1e-3 L allowed
// here), checked in microseconds before any solve. False, with *why naming
// the strips and the distances, when they fail.
//  - pose: every clamp point within a strip length of the part of its rail
//    the prismatic limits allow;
//  - inputs: every two bases no farther apart than the two strips' lengths
//    plus the distance between their clamp points on the platform.
bool pose_within_reach(const Model& model, const Pose& pose, std::string* why);
bool inputs_within_reach(const Model& model, const Inputs& u, std::string* why);

// The input metric in which the redundancy is walked and inputs are
// compared (the one `nearest` weighs by default): q in units of `length`
// (a strip length), psi in rad; and back.
Inputs scaled_inputs(const Inputs& u, double length);
Inputs unscaled_inputs(const Inputs& scaled, double length);

// Limbs by increasing q along the rail, e.g. "3-1-2"; ties keep limb order.
std::string limb_order(const Inputs& u);

// Sign of cross(chord, midpoint - base) for a strip polyline base..tip:
// +1 bows to the left of its chord, -1 to the right, 0 straight (|cross| below
// 1e-9 L^2, i.e. far below any bending the model resolves).
int bending_direction(const std::vector<se2::Vec2>& points);

// Differential drive: (q, psi) <-> motor angles (phi1, phi2) of one limb.
std::array<double, 2> motor_angles(const DifferentialDrive& drive, double q, double psi);

// A configuration where all three strips are straight and unloaded: the
// platform pose and the inputs that hold it (for the default model, the home
// configuration of docs/model.md §12). Throws std::runtime_error if the rails admit
// none near the rails' mean normal.
struct StraightConfiguration {
  Pose pose;
  Inputs inputs;
};
StraightConfiguration straight_configuration(const Model& model);

}  // namespace ppcm
