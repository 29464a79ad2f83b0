// A turn about the vertical: objects stand upright on the table (z up), so the look-alike
// placements of one object are its turns about the vertical line through it. The twin
// choice's turned answer and the probe start's turned starts are such turns.
#pragma once

#include <Eigen/Core>

namespace adpro {

// The rigid transform that turns by `angle_rad` about the vertical line through `through`
// (world frame): it leaves `through` where it is.
Eigen::Matrix4d TurnAboutVertical(const Eigen::Vector3d& through, double angle_rad);

}  // namespace adpro
