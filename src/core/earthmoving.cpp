#include "loader_dem/earthmoving.h"

#include <cmath>
#include <limits>

namespace loader_dem {

double rankine_passive(double phi) {
  const double t = std::tan(M_PI / 4 + phi / 2);
  return t * t;
}

EarthmovingForce earthmoving_force_at(const EarthmovingInput& in, double beta) {
  EarthmovingForce f;
  f.beta = beta;
  const double ad = in.alpha + in.delta;
  const double s = std::sin(beta - in.psi);
  const double den = std::cos(ad) + std::sin(ad) / std::tan(beta + in.phi);
  if (!(s > 0) || !(den > 0) || !(beta < M_PI / 2 + 1e-12) || !(in.alpha > 0 && in.alpha < M_PI)) return f;
  const double cot_a = 1.0 / std::tan(in.alpha);
  // x_B / d in the form without tan(beta), finite up to a vertical plane.
  const double xb = (1.0 + cot_a * std::tan(in.psi)) * std::cos(in.psi) * std::cos(beta) / s;
  const double wedge = (1.0 + cot_a * std::tan(in.psi)) * std::cos(in.psi) *
                       (std::cos(beta) + cot_a * std::sin(beta)) / s;  // (x_B / d)(1 + cot alpha tan beta)
  f.n_gamma = wedge / (2.0 * den);
  f.n_q = (xb + cot_a) / den;
  f.force = in.width * (in.gamma * in.depth * in.depth * f.n_gamma + in.q * in.depth * f.n_q);
  f.horizontal = f.force * std::sin(ad);
  f.vertical = f.force * std::cos(ad);
  f.valid = std::isfinite(f.force) && f.n_gamma > 0;
  return f;
}

EarthmovingForce earthmoving_force(const EarthmovingInput& in) {
  // The factors, not F, are minimised: a zero depth or weight still has a
  // failure angle.
  auto cost = [&](double beta) {
    const EarthmovingForce f = earthmoving_force_at(in, beta);
    if (!f.valid) return std::numeric_limits<double>::infinity();
    const double g = in.gamma * in.depth, q = in.q;
    return g > 0 || q > 0 ? g * f.n_gamma + q * f.n_q : f.n_gamma;
  };
  const double lo = in.psi, hi = M_PI / 2;
  const int n = 2000;
  int best = -1;
  double best_c = std::numeric_limits<double>::infinity();
  for (int k = 1; k < n; ++k) {
    const double c = cost(lo + (hi - lo) * k / n);
    if (c < best_c) { best_c = c; best = k; }
  }
  if (best < 0) return EarthmovingForce{};
  double a = lo + (hi - lo) * (best - 1) / n, b = lo + (hi - lo) * (best + 1) / n;
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = b - g * (b - a), x2 = a + g * (b - a), c1 = cost(x1), c2 = cost(x2);
  while (b - a > 1e-10) {
    if (c1 <= c2) { b = x2; x2 = x1; c2 = c1; x1 = b - g * (b - a); c1 = cost(x1); }
    else { a = x1; x1 = x2; c1 = c2; x2 = a + g * (b - a); c2 = cost(x2); }
  }
  EarthmovingForce f = earthmoving_force_at(in, 0.5 * (a + b));
  if (!f.valid) f = earthmoving_force_at(in, lo + (hi - lo) * best / n);
  return f;
}

}  // namespace loader_dem
