// Jammed-start relaxation (relax.h): step() with its integrate stage
// replaced by a speed-limited, quenched one.
#include "loader_dem/relax.h"

#include <algorithm>
#include <cmath>
#include <string_view>

#include "stages.h"

namespace loader_dem {

double max_overlap_ratio(const Model& model, const State& state) {
  State s = state;  // the stages update histories and lists
  Scratch sc;
  stage_bucket(model, s, sc, s.bucket);  // the bucket stays where it is
  stage_neighbours(model, s, sc);
  stage_contacts(model, s, sc);
  double worst = 0;
  for (const PairContact& c : s.pairs) {  // every candidate, asleep or not, in double
    const double overlap = s.radius[c.i] + s.radius[c.j] - std::hypot(s.x[c.i] - s.x[c.j], s.y[c.i] - s.y[c.j]);
    if (overlap > 0) worst = std::max(worst, overlap / std::min(s.radius[c.i], s.radius[c.j]));
  }
  for (const Touch& t : sc.touch_walls) worst = std::max(worst, t.overlap / s.radius[s.wall_pairs[t.k].i]);
  for (const Touch& t : sc.touch_bucket) worst = std::max(worst, t.overlap / s.radius[s.bucket_contacts[t.k].i]);
  return worst;
}

RelaxReport relax_overlaps(const Model& model, State& s, const RelaxParams& par) {
  RelaxReport rep;
  // Normal springs and dashpots only: friction would hold discs in their
  // jammed places, gravity would compete with the push.
  Model m = model;
  m.gravity = Vec2::Zero();
  m.material.friction_particle = m.material.friction_bucket = m.material.friction_wall = 0.0;
  m.material.rolling_friction = 0.0;
  m.sleep.enabled = false;
  m.has_bucket = false;
  rep.initial_overlap = rep.final_overlap = max_overlap_ratio(m, s);
  if (!(rep.initial_overlap > par.trigger_overlap_ratio)) {
    rep.converged = true;
    return rep;
  }
  rep.relaxed = true;
  const State start = s;
  const int n = s.size();
  std::fill(s.vx.begin(), s.vx.end(), 0.0);
  std::fill(s.vy.begin(), s.vy.end(), 0.0);
  std::fill(s.omega.begin(), s.omega.end(), 0.0);
  std::fill(s.asleep.begin(), s.asleep.end(), uint8_t(0));
  Scratch sc;
  const double dt = m.dt, vmax = par.max_speed;
  const int64_t max_steps = int64_t(std::ceil(par.max_time / dt));
  for (rep.steps = 0; rep.steps < max_steps; ++rep.steps) {
    // step() with its integrate stage replaced by the limited, quenched one.
    StepReport r;
    stage_bucket(m, s, sc, s.bucket);
    stage_neighbours(m, s, sc);
    stage_contacts(m, s, sc);
    stage_forces(m, s, sc, r);
    rep.final_overlap = r.max_overlap_ratio;
    if (r.max_overlap_ratio <= par.target_overlap_ratio) break;
    for (int i : sc.awake) {
      double vx = s.vx[i] + sc.fx[i] * s.inv_mass[i] * dt;
      double vy = s.vy[i] + sc.fy[i] * s.inv_mass[i] * dt;
      if (vx * sc.fx[i] + vy * sc.fy[i] < 0.0) vx = vy = 0.0;  // moving against the push: quench
      const double v = std::hypot(vx, vy);
      if (v > vmax) { vx *= vmax / v; vy *= vmax / v; }
      if (!std::isfinite(vx) || !std::isfinite(vy)) vx = vy = 0.0;
      s.vx[i] = vx;
      s.vy[i] = vy;
      s.x[i] += vx * dt;
      s.y[i] += vy * dt;
    }
    ++s.step;
    sc.last_step = s.step;
  }
  rep.converged = rep.final_overlap <= par.target_overlap_ratio;
  for (int i = 0; i < n; ++i)
    rep.max_displacement = std::max(rep.max_displacement, std::hypot(s.x[i] - start.x[i], s.y[i] - start.y[i]));
  // Keep the relaxed positions only: what the caller listed stays as it was.
  State::for_each_disc_field([&](std::string_view name, auto field) {
    if (name != "x" && name != "y") s.*field = start.*field;
  });
  s.time = start.time;
  s.step = start.step;
  s.bucket = start.bucket;
  s.bucket_prev = start.bucket_prev;
  s.pairs.clear();
  s.wall_pairs.clear();
  s.bucket_contacts.clear();
  s.anchor_x.clear();
  s.anchor_y.clear();
  return rep;
}

}  // namespace loader_dem
