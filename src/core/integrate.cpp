// Integrate stage: semi-implicit Euler (see step.h for why), awake discs
// only. The same loop notes whether a moved disc left the domain or is no
// longer finite (Scratch::left_domain), so the guard scans only then.
#include "stages.h"

namespace loader_dem {

void stage_integrate(const Model& model, State& s, Scratch& sc) {
  const double dt = model.dt;
  double* __restrict x = s.x.data();
  double* __restrict y = s.y.data();
  double* __restrict vx = s.vx.data();
  double* __restrict vy = s.vy.data();
  double* __restrict om = s.omega.data();
  double* __restrict ang = s.angle.data();
  const double* __restrict im = s.inv_mass.data();
  const double* __restrict ii = s.inv_inertia.data();
  const double* __restrict fx = sc.fx.data();
  const double* __restrict fy = sc.fy.data();
  const double* __restrict tq = sc.torque.data();
  const int32_t* __restrict awake = sc.awake.data();
  const Domain& dom = model.domain;
  const double x0 = dom.x_min, x1 = dom.x_max, y0 = dom.y_min, y1 = dom.y_max;
  auto advance = [&](int c, int64_t b, int64_t e) {
    bool outside = false;
    for (int64_t q = b; q < e; ++q) {
      const int i = awake[q];
      vx[i] += fx[i] * im[i] * dt;
      vy[i] += fy[i] * im[i] * dt;
      om[i] += tq[i] * ii[i] * dt;
      x[i] += vx[i] * dt;
      y[i] += vy[i] * dt;
      ang[i] += om[i] * dt;
      outside |= !((x[i] >= x0) & (x[i] <= x1) & (y[i] >= y0) & (y[i] <= y1));  // NaN: outside
    }
    sc.chunk_outside[c] = outside;
  };
  const int chunks = for_chunks(model, sc, int64_t(sc.awake.size()), advance);
  sc.left_domain = false;
  for (int c = 0; c < chunks; ++c) sc.left_domain |= sc.chunk_outside[c] != 0;
}

}  // namespace loader_dem
