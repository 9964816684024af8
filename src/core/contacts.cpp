// Contacts stage: narrow phase over the active candidates and the walls.
// A candidate that does not touch has its history cleared (separation
// clears it); candidates between two sleepers are not visited, so their
// contacts stay frozen. Bucket contacts are found from the cell grid around
// the bucket and keep their history by a sorted merge.
#include <algorithm>
#include <cmath>

#include "loader_dem/contact_law.h"
#include "loader_dem/geometry.h"
#include "loader_dem/step.h"

namespace loader_dem {

void bucket_world(const BucketShape& shape, const BucketPose& pose, std::vector<Vec2>& out) {
  const double c = std::cos(pose.angle), s = std::sin(pose.angle);
  out.clear();
  for (const Vec2& q : shape.outline.points)
    out.emplace_back(pose.x + c * q.x() - s * q.y(), pose.y + s * q.x() + c * q.y());
}

std::vector<Vec2> bucket_world(const BucketShape& shape, const BucketPose& pose) {
  std::vector<Vec2> out;
  bucket_world(shape, pose, out);
  return out;
}

namespace {

// Narrow phase and contact law of active pairs [b, e) into their slots, in
// Real arithmetic (positions are differenced in double first, so float
// loses nothing to the pile's absolute coordinates).
template <class Real>
void pair_pass(const Model& model, State& s, Scratch& sc, Scratch::PairSlot<Real>* __restrict out, int chunk,
               int64_t b, int64_t e) {
  const double* __restrict x = s.x.data();
  const double* __restrict y = s.y.data();
  const double* __restrict vx = s.vx.data();
  const double* __restrict vy = s.vy.data();
  const double* __restrict om = s.omega.data();
  const double* __restrict rad = s.radius.data();
  const double* __restrict im = s.inv_mass.data();
  const uint8_t* __restrict asleep = s.asleep.data();
  const int32_t* __restrict act = sc.active_pairs.data();
  PairContact* __restrict pairs = s.pairs.data();
  const ContactParamsT<Real> par = contact_params<Real>(model.material, model.material.friction_particle);
  const Real dt = Real(model.dt);
  const double wake_v2 = model.sleep.speed * model.sleep.speed, wake_f = model.sleep.wake_force;
  double worst = 0.0;
  int32_t touching = 0;
  std::vector<int32_t>& wake = sc.chunk_wake[chunk];
  wake.clear();
  for (int64_t q = b; q < e; ++q) {
    PairContact& c = pairs[act[q]];
    const int i = c.i, j = c.j;
    const double dxd = x[i] - x[j], dyd = y[i] - y[j], rsumd = rad[i] + rad[j];
    const double d2d = dxd * dxd + dyd * dyd;
    Scratch::PairSlot<Real>& f = out[q];
    if (d2d >= rsumd * rsumd || d2d == 0.0) {
      c.spring_t = c.rolling_m = 0.0;
      f = {Real(0), Real(0), Real(0), Real(0)};
      continue;
    }
    ++touching;
    const Real dx = Real(dxd), dy = Real(dyd), ri = Real(rad[i]), rj = Real(rad[j]), rsum = ri + rj;
    const Real d = std::sqrt(Real(d2d)), inv = Real(1) / d;
    const Real nx = dx * inv, ny = dy * inv, tx = -ny, ty = nx, overlap = rsum - d;
    const Real w = Real(om[i]) * ri + Real(om[j]) * rj;
    const Real vrx = Real(vx[i] - vx[j]) - w * tx, vry = Real(vy[i] - vy[j]) - w * ty;
    // The rolling terms (two divisions) only when rolling resistance is on.
    const bool roll = par.mu_r > Real(0);
    const ContactKinematicsT<Real> k{overlap, vrx * nx + vry * ny, vrx * tx + vry * ty, Real(om[i] - om[j]),
                                     roll ? ri * rj / rsum : Real(0), roll ? Real(1.0 / (im[i] + im[j])) : Real(0)};
    Real spring = Real(c.spring_t), rolling = Real(c.rolling_m);
    const ContactForceT<Real> law = evaluate_contact(par, k, dt, spring, rolling);
    c.spring_t = spring;
    c.rolling_m = rolling;
    f.fx = law.f_n * nx - law.f_t * tx;
    f.fy = law.f_n * ny - law.f_t * ty;
    f.ti = ri * law.f_t - law.m_roll;
    f.tj = rj * law.f_t + law.m_roll;
    if (asleep[i] != asleep[j]) {
      // A moving (or, with wake_force, pushing) disc pressing on a sleeper wakes it.
      const int a = asleep[i] ? j : i;
      const double v2 = vx[a] * vx[a] + vy[a] * vy[a];
      if (v2 > wake_v2 || (wake_f > 0 && double(law.f_n) > wake_f)) wake.push_back(asleep[i] ? i : j);
    }
    const double r_min = std::min(rad[i], rad[j]);
    if (double(overlap) > worst * r_min) worst = double(overlap) / r_min;  // divides only on a new maximum
  }
  sc.chunk_overlap[chunk] = worst;
  sc.chunk_touching[chunk] = touching;
}

}  // namespace

void stage_contacts(const Model& model, State& s, Scratch& sc) {
  sc.touch_walls.clear();
  sc.touch_bucket.clear();

  // Pairs: narrow phase and contact law in one pass, one slot per active
  // pair (parallel chunks; each slot depends only on its own pair).
  const int64_t n_pairs = int64_t(sc.active_pairs.size());
  if (model.numerics.contact_precision == Precision::kFloat) {
    sc.pair_force.clear();
    sc.pair_force_f.resize(n_pairs);
    sc.pair_chunks = for_chunks(model, sc, n_pairs, [&](int c, int64_t b, int64_t e) {
      pair_pass<float>(model, s, sc, sc.pair_force_f.data(), c, b, e);
    });
  } else {
    sc.pair_force_f.clear();
    sc.pair_force.resize(n_pairs);
    sc.pair_chunks = for_chunks(model, sc, n_pairs, [&](int c, int64_t b, int64_t e) {
      pair_pass<double>(model, s, sc, sc.pair_force.data(), c, b, e);
    });
  }

  if (sc.segment_of.size() != size_t(model.static_segments())) {
    sc.segment_of.clear();
    for (int w = 0; w < int(model.walls.size()); ++w)
      for (int k = 0; k < model.walls[w].segments(); ++k) sc.segment_of.emplace_back(w, k);
  }
  for (int k : sc.active_walls) {
    WallContact& c = s.wall_pairs[k];
    const auto& wl = model.walls[sc.segment_of[c.segment].first];
    const Vec2 ctr(s.x[c.i], s.y[c.i]);
    Vec2 p;
    bool touching = false;
    double dx = 0, dy = 0, d2 = 0;
    const double r = s.radius[c.i];
    if (owned_contact_point(wl.points, sc.segment_of[c.segment].second, ctr, &p)) {
      dx = ctr.x() - p.x();
      dy = ctr.y() - p.y();
      d2 = dx * dx + dy * dy;
      touching = d2 < r * r && d2 > 0.0;
    }
    if (!touching) {
      c.spring_t = c.rolling_m = 0.0;
      continue;
    }
    const double d = std::sqrt(d2);
    sc.touch_walls.push_back({k, dx / d, dy / d, r - d, p.x(), p.y()});
  }

  // Bucket: candidates from the grid, contacts in (particle, segment) order.
  sc.next_bucket.clear();
  if (model.has_bucket && model.bucket.outline.segments() > 0) {
    bucket_world(model.bucket, s.bucket, sc.bucket_now);
    const auto& bw = sc.bucket_now;
    double bx0 = bw[0].x(), bx1 = bx0, by0 = bw[0].y(), by1 = by0;
    for (const Vec2& p : bw) {
      bx0 = std::min(bx0, p.x()); bx1 = std::max(bx1, p.x());
      by0 = std::min(by0, p.y()); by1 = std::max(by1, p.y());
    }
    particles_near(model, s, sc, bx0, bx1, by0, by1, 0.0, sc.near_bucket);
    const int n_static = model.static_segments();
    size_t o = 0;
    const auto& old = s.bucket_contacts;
    for (int i : sc.near_bucket) {
      const Vec2 ctr(s.x[i], s.y[i]);
      const double r = s.radius[i];
      if (ctr.x() + r < bx0 || ctr.x() - r > bx1 || ctr.y() + r < by0 || ctr.y() - r > by1) continue;
      for (int k = 0; k + 1 < int(bw.size()); ++k) {
        Vec2 p;
        if (!owned_contact_point(bw, k, ctr, &p)) continue;
        const double dx = ctr.x() - p.x(), dy = ctr.y() - p.y();
        const double d2 = dx * dx + dy * dy;
        if (d2 >= r * r || d2 == 0.0) continue;
        const int seg = n_static + k;
        WallContact c{i, seg, 0.0, 0.0};
        while (o < old.size() && (old[o].i < i || (old[o].i == i && old[o].segment < seg))) ++o;
        if (o < old.size() && old[o].i == i && old[o].segment == seg) {
          c.spring_t = old[o].spring_t;
          c.rolling_m = old[o].rolling_m;
        }
        const double d = std::sqrt(d2);
        sc.touch_bucket.push_back({int32_t(sc.next_bucket.size()), dx / d, dy / d, r - d, p.x(), p.y()});
        sc.next_bucket.push_back(c);
        if (s.asleep[i]) sc.wake.push_back(i);
      }
    }
  }
  s.bucket_contacts.swap(sc.next_bucket);
}

}  // namespace loader_dem
