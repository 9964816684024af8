// Integrate stage: semi-implicit Euler (see step.h for why), awake discs only.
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
  auto advance = [&](int64_t b, int64_t e) {
    for (int64_t q = b; q < e; ++q) {
      const int i = awake[q];
      vx[i] += fx[i] * im[i] * dt;
      vy[i] += fy[i] * im[i] * dt;
      om[i] += tq[i] * ii[i] * dt;
      x[i] += vx[i] * dt;
      y[i] += vy[i] * dt;
      ang[i] += om[i] * dt;
    }
  };
  const int64_t n = int64_t(sc.awake.size());
  if (WorkerPool* pool = pool_for(model, sc, size_t(n)))
    pool->run(n, [&](int, int64_t b, int64_t e) { advance(b, e); });
  else
    advance(0, n);
}

}  // namespace loader_dem
