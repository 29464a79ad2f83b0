// Geodesic interpolation between poses, on SO(3) x R^3: the rotation follows the shortest
// great arc (slerp) and the position a straight line, each at constant speed. This is what
// a controller executing an action trajectory expects between two keyposes (the screw
// motion of SE(3) would bend the position path with the rotation).
#pragma once

#include "adpro/geometry/pose.h"

namespace adpro {

// s in [0, 1] (clamped): s = 0 gives `from`, s = 1 gives `to`, and the rotation angle from
// `from` grows linearly with s.
Pose InterpolatePose(const Pose& from, const Pose& to, double s);

}  // namespace adpro
