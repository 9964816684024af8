// The critical time step of the explicit scheme for this contact law, and
// the check a scene's dt must pass. The derivation (linear analysis,
// Gershgorin's bound, the damped stability limit of semi-implicit Euler, the
// rotational mode) is in docs/stability.md, "The time-step guard"; the
// measured edges it is checked against are in bench/stress/results.
#pragma once

#include <string>

#include "loader_dem/model.h"

namespace loader_dem {

struct TimestepLimits {
  double critical = 0;      // stability limit of the normal (and tangential) springs [s]
  double rotational = 0;    // accuracy limit of the sticking tangential springs with rotation [s]
  double contact_time = 0;  // t_c of the lightest pair [s]
  double safe = 0;          // what the guard allows: min(kSafeFraction x critical, rotational) [s]
  double min_mass = 0;      // [kg]
};
constexpr int kCoordinationBound = 6;
constexpr double kSafeFraction = 0.5;
constexpr double kAutoDtDivisor = 10.0;  // time.dt: auto = t_c / 10 (capped at the safe limit)
TimestepLimits timestep_limits(const Model& model, double min_radius);
// Empty when dt is safe, else a message saying why and how to override.
std::string check_timestep(const Model& model, double min_radius);

}  // namespace loader_dem
