// The critical time step of the explicit scheme for this contact law, and
// the check a scene's dt must pass. The derivation (linear analysis,
// Gershgorin's bound, the damped stability limit of semi-implicit Euler, the
// rotational mode) is in docs/stability.md, "The time-step guard"; the
// measured edges it is checked against are in bench/stress/results. What
// the fast profile changes, and why, is in docs/stability.md, "The fast
// profile".
#pragma once

#include <string>

#include "loader_dem/model.h"

namespace loader_dem {

struct TimestepLimits {
  double critical = 0;      // stability limit of the normal and tangential springs and the rolling dashpot [s]
  double rotational = 0;    // accuracy limit of the sticking tangential springs with rotation [s]
  double contact_time = 0;  // t_c of the lightest pair [s]
  // What the guard allows for the model's profile [s]: paper,
  // min(kSafeFraction x critical, rotational); fast, kFastFraction x critical.
  double safe = 0;
  double min_mass = 0;      // [kg]
};
constexpr int kCoordinationBound = 6;
constexpr double kSafeFraction = 0.5;
constexpr double kFastFraction = 0.8;    // the fast profile's dt and limit, of the critical step
constexpr double kAutoDtDivisor = 10.0;  // time.dt: auto = t_c / 10 (capped at the safe limit)
TimestepLimits timestep_limits(const Model& model, double min_radius);
// Empty when dt is safe, else a message saying why and how to override.
std::string check_timestep(const Model& model, double min_radius);

// The fast profile's guard check interval for a time step dt [s]: the
// default's number of steps between checks.
double fast_check_interval(double dt);
// The fast profile's sleep threshold [m/s] at model.dt, for a pile `depth`
// deep [m] of discs `diameter` wide [m]: the jitter that the
// friction-capped rotational mode gives a disc at the bottom of the pile
// (carrying all of it) once dt is past the rotational bound, never below
// the default threshold.
double fast_sleep_speed(const Model& model, double min_radius, double depth, double diameter);

}  // namespace loader_dem
