// Time-step limits (timestep.h; derived in docs/stability.md).
#include "loader_dem/timestep.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "loader_dem/guard.h"

namespace loader_dem {

TimestepLimits timestep_limits(const Model& model, double min_radius) {
  TimestepLimits t;
  const Material& m = model.material;
  t.min_mass = model.mass(min_radius);
  // The normal and the tangential law each bound the step; the smaller wins.
  auto bound = [&](double k, double eta) {
    const double w_max = std::sqrt(2.0 * kCoordinationBound * k / t.min_mass);
    // C = (eta / k) K: the stiffest mode is also the most damped one.
    const double zeta = eta * w_max / (2.0 * k);
    // (2 / w)(sqrt(1 + z^2) - z), written without the cancellation at large z.
    return 2.0 / w_max / (std::sqrt(1.0 + zeta * zeta) + zeta);
  };
  t.critical = std::min(bound(m.k_n, m.eta_n), bound(m.k_s, m.eta_s));
  // Rolling resistance adds a spring and a dashpot on the spin: a disc of
  // the smallest mass on a wall (R = r, m* = m) with Z - 1 equal neighbours
  // turning the other way (R = r / 2, m* = m / 2, twice its spin as the
  // relative rate) turns with its own I = f m r^2 against K = the springs'
  // sum and C = the dashpots'. The dashpot is the stiff part: past this
  // bound its explicit step overshoots, and the slider keeps the couples
  // from blowing up but not from pumping energy into the pile.
  if (m.rolling_friction > 0) {
    const double r = min_radius, inertia = model.inertia(r), moment = 1.0 + model.inertia_factor();
    const double mu_r2 = m.rolling_friction * m.rolling_friction, pairs = 2.0 * (kCoordinationBound - 1);
    auto spring = [&](double rr) { return 2.25 * m.k_n * mu_r2 * rr * rr; };
    auto dashpot = [&](double rr, double ms) {
      return m.rolling_damping_ratio * 2.0 * std::sqrt(moment * ms * rr * rr * spring(rr));
    };
    const double k = spring(r) + pairs * spring(0.5 * r);
    const double c = dashpot(r, t.min_mass) + pairs * dashpot(0.5 * r, 0.5 * t.min_mass);
    const double w = std::sqrt(k / inertia), zeta = c / (2.0 * std::sqrt(k * inertia));
    t.critical = std::min(t.critical, 2.0 / w / (std::sqrt(1.0 + zeta * zeta) + zeta));
  }
  // Every disc turning the same way against sticking tangential springs:
  // omega_r^2 = 2 Z k_s r^2 / I. Only friction makes the springs stick.
  const double mu = std::max({m.friction_particle, m.friction_bucket, m.friction_wall});
  t.rotational = mu > 0 ? bound(m.k_s / model.inertia_factor(), m.eta_s / model.inertia_factor()) : INFINITY;
  const double ms = 0.5 * t.min_mass;
  const double g = m.eta_n / (2.0 * ms);
  const double w2 = m.k_n / ms - g * g;
  t.contact_time = w2 > 0 ? M_PI / std::sqrt(w2) : INFINITY;
  // The fast profile gives up the rotational accuracy bound: friction caps
  // that mode, so past it the pile jitters instead of blowing up.
  t.safe = model.profile == Profile::kFast ? kFastFraction * t.critical
                                           : std::min(kSafeFraction * t.critical, t.rotational);
  return t;
}

std::string check_timestep(const Model& model, double min_radius) {
  const TimestepLimits t = timestep_limits(model, min_radius);
  if (model.dt <= t.safe) return "";
  std::ostringstream os;
  os << "time step " << model.dt << " s exceeds the safe limit " << t.safe << " s (";
  if (model.profile == Profile::kFast)
    os << "numerics.profile fast: " << kFastFraction << " x critical " << t.critical << " s";
  else
    os << "the smaller of " << kSafeFraction << " x critical " << t.critical << " s and the rotational limit "
       << t.rotational << " s";
  os << ", for k " << std::max(model.material.k_n, model.material.k_s) << " N/m, smallest disc mass " << t.min_mass
     << " kg, coordination " << kCoordinationBound;
  if (model.material.rolling_friction > 0)
    os << ", rolling resistance " << model.material.rolling_friction << " with damping ratio "
       << model.material.rolling_damping_ratio;
  os << "; contact time " << t.contact_time
     << " s); set time.allow_unsafe_dt: true to override";
  return os.str();
}

double fast_check_interval(double dt) {
  const double steps = GuardParams{}.check_interval / Model{}.dt;
  return steps * dt;
}

double fast_sleep_speed(const Model& model, double min_radius, double depth, double diameter) {
  if (!(model.dt > timestep_limits(model, min_radius).rotational)) return SleepParams{}.speed;
  // A disc under n layers carries about n of their weights; past the
  // rotational bound its tangential forces flip by up to mu F_n each step,
  // which spins its surface by about mu g n dt / beta. Taken at the pile's
  // full depth, the most loaded layer, resting discs sleep at every depth.
  const double layers = depth / (diameter * std::sqrt(3.0) / 2.0);
  const double jitter = model.material.friction_particle * std::abs(model.gravity.y()) * layers * model.dt /
                        model.inertia_factor();
  return std::max(SleepParams{}.speed, jitter);
}

}  // namespace loader_dem
