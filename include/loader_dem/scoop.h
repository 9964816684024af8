// The paper's scoop: penetrate horizontally a distance D, then lift along a
// line at angle theta until the tip is on the pile surface (slope alpha).
//
// The scooped region is the triangle toe - end of penetration - point where
// the lift line meets the slope. With the toe at the origin, the lift line
// from (D, 0) at angle theta meets y = x tan(alpha) after a length
//   s = D sin(alpha) / sin(theta - alpha),
// so the area is
//   S = D^2 sin(alpha) sin(theta) / (2 sin(theta - alpha)).
// Eq. 19 as printed has (sin(theta) - sin(alpha)) in place of sin(theta - alpha);
// for a vertical lift that gives D^2 sin(a) / (2 (1 - sin(a))) instead of the
// triangle's D^2 tan(a) / 2 (1.88x larger at 34 deg). We use the triangle.
#pragma once

#include "loader_dem/trajectory.h"

namespace loader_dem {

// Area of the scooped triangle [m^2] for penetration D [m], slope alpha and
// lift angle theta [rad], theta > alpha.
double scooped_area(double depth, double alpha, double theta);
// Eq. 19 exactly as printed in the paper, for comparison [m^2].
double printed_eq19_area(double depth, double alpha, double theta);
// D [m] whose scooped area equals `area` [m^2].
double depth_for_area(double area, double alpha, double theta);
// Length of the lift [m] from the end of penetration to the slope.
double lift_length(double depth, double alpha, double theta);

struct ScoopPlan {
  double toe_x = 0.0;       // x of the pile toe [m]
  double floor_y = 0.0;     // height of the bucket bottom during penetration [m]
  double start_x = -0.02;   // tip x at t = 0 [m]
  double depth = 0.1;       // D, penetration past the toe [m]
  double alpha = 0.0;       // pile slope [rad]
  double theta = 1.5707963267948966;  // lift direction [rad]
  double penetration_speed = 0.05;    // [m/s]
  double lift_speed = 0.05;           // along the lift line [m/s]
  double angle = 0.0;                 // bucket angle held throughout [rad]
};

// Waypoints: start -> toe -> toe + D (horizontal), then the lift.
Trajectory scoop_trajectory(const ScoopPlan& plan);
// Time at which penetration ends and lifting starts [s].
double penetration_end_time(const ScoopPlan& plan);
// Horizontal penetration X [m] of the tip at `b` past the toe at toe_x [m].
inline double penetration(double toe_x, const BucketPose& b) {
  const double x = b.x - toe_x;
  return x > 0 ? x : 0.0;
}

}  // namespace loader_dem
