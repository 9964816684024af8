// Forces stage: per-disc sums of the pair slots (the pair law ran in the
// contacts stage), gravity and air drag, then the wall and bucket contact
// laws. The frame of a contact is n (from j or the wall towards i) and
// t = perp(n); the tangential spring is a scalar along t, so it turns with
// the contact as the paper's incremental law implies in 2D.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "contact_law.h"
#include "stages.h"

namespace loader_dem {

namespace {

struct Accumulate {
  State& s;
  Scratch& sc;
  StepReport& rep;
  double dt;

  // Applies a wall contact to disc i; (fx, fy) is the force on the disc [N]
  // and `couple` the rolling torque the wall takes back [N*m].
  void wall(const ContactParams& par, const Touch& t, WallContact& h, double wvx, double wvy,
            double womega, double* fx = nullptr, double* fy = nullptr, double* couple = nullptr) {
    const int i = h.i;
    const double nx = t.nx, ny = t.ny, tx = -ny, ty = nx, ri = s.radius[i];
    const double w = s.omega[i] * ri;
    const double vrx = s.vx[i] - w * tx - wvx, vry = s.vy[i] - w * ty - wvy;
    // The mass is read only with rolling resistance: a division saved.
    ContactKinematics k{t.overlap, vrx * nx + vry * ny, vrx * tx + vry * ty, s.omega[i] - womega, ri,
                        par.mu_r > 0.0 ? 1.0 / s.inv_mass[i] : 0.0};
    const ContactForce f = evaluate_contact(par, k, dt, h.spring_t, h.rolling_m);
    const double gx = f.f_n * nx - f.f_t * tx, gy = f.f_n * ny - f.f_t * ty;
    sc.fx[i] += gx;
    sc.fy[i] += gy;
    sc.torque[i] += ri * f.f_t - f.m_roll;
    // Divides only when the ratio may exceed the maximum: below the
    // threshold (a margin far beyond rounding) it cannot, so the maximum
    // is the one every ratio would give.
    if (!(t.overlap < rep.max_overlap_ratio * ri * (1.0 - 1e-12)))
      rep.max_overlap_ratio = std::max(rep.max_overlap_ratio, t.overlap / ri);
    if (fx) *fx = gx;
    if (fy) *fy = gy;
    if (couple) *couple = f.m_roll;
  }
};

// (fx, fy) as one value of two lanes: each lane's sum is the scalar one,
// operation for operation (x - v is x + (-1) v for every number v).
typedef double Pair __attribute__((vector_size(16)));

// Sums for awake discs [b, e) of `awake`: gravity, air drag and the pair
// slots in the disc's fixed entry order.
void gather(const Model& model, State& s, Scratch& sc, const Scratch::PairForce* __restrict slot, int64_t b,
            int64_t e) {
  const double gx = model.gravity.x(), gy = model.gravity.y(), cd = model.material.air_drag;
  const double* __restrict vx = s.vx.data();
  const double* __restrict vy = s.vy.data();
  const double* __restrict mass = sc.awake_mass.data();
  const int32_t* __restrict awake = sc.awake.data();
  const int32_t* __restrict start_of = sc.awake_pair_start.data();
  const int32_t* __restrict entry = sc.awake_pair_entry.data();
  double* __restrict fxs = sc.fx.data();
  double* __restrict fys = sc.fy.data();
  double* __restrict tqs = sc.torque.data();
  for (int64_t a = b; a < e; ++a) {
    const int i = awake[a];
    const double m = mass[a];
    Pair f2 = {m * gx - cd * vx[i], m * gy - cd * vy[i]};
    double tq = 0.0;
    const int32_t q1 = start_of[a + 1];
    for (int32_t q = start_of[a]; q < q1; ++q) {
      const int32_t en = entry[q];
      const Scratch::PairForce& f = slot[en >> 1];
      Pair g;
      std::memcpy(&g, &f.fx, sizeof g);
      if (en & 1) {
        f2 -= g;
        tq += f.tj;
      } else {
        f2 += g;
        tq += f.ti;
      }
    }
    fxs[i] = f2[0];
    fys[i] = f2[1];
    tqs[i] = tq;
  }
}

}  // namespace

void stage_forces(const Model& model, State& s, Scratch& sc, StepReport& rep) {
  const int n = s.size();
  const Material& mat = model.material;
  const double dt = model.dt;
  if (int(sc.fx.size()) != n) {
    sc.fx.assign(n, 0.0);
    sc.fy.assign(n, 0.0);
    sc.torque.assign(n, 0.0);
  }
  const ContactParams pb = contact_params(mat, mat.friction_bucket);
  const ContactParams pw = contact_params(mat, mat.friction_wall);
  Accumulate acc{s, sc, rep, dt};

  // Pairs: each awake disc sums its slots in its fixed entry order (so the
  // sums do not depend on the thread count), plus gravity and air drag.
  // Only awake discs are integrated, so only their sums are formed.
  for (int c = 0; c < sc.pair_chunks; ++c) {
    rep.max_overlap_ratio = std::max(rep.max_overlap_ratio, sc.chunk_overlap[c]);
    sc.wake.insert(sc.wake.end(), sc.chunk_wake[c].begin(), sc.chunk_wake[c].end());
  }
  const int64_t n_awake = int64_t(sc.awake.size());
  for_chunks(model, sc, n_awake, [&](int, int64_t b, int64_t e) { gather(model, s, sc, sc.pair_force.data(), b, e); });

  for (const Touch& t : sc.touch_walls) acc.wall(pw, t, s.wall_pairs[t.k], 0.0, 0.0, 0.0);

  // Bucket: the wall moves with the bucket material point at the contact.
  const BucketStep& bucket = sc.bucket;
  for (const Touch& t : sc.touch_bucket) {
    const double qx = t.px - s.bucket.x, qy = t.py - s.bucket.y;
    double wvx, wvy;
    bucket.velocity_at(t.px, t.py, dt, &wvx, &wvy);
    WallContact& h = s.bucket_contacts[t.k];
    double fx, fy, couple;
    acc.wall(pb, t, h, wvx, wvy, bucket.turn / dt, &fx, &fy, &couple);
    // Reaction on the bucket, torque about its tip: the force's moment and,
    // with rolling resistance, the couple the disc feels as -couple.
    rep.fx -= fx;
    rep.fy -= fy;
    rep.torque -= qx * fy - qy * fx;
    if (pb.mu_r > 0.0) rep.torque += couple;
  }
  rep.bucket_contacts = int(sc.touch_bucket.size());
  rep.contacts = int(sc.pair_touching + int64_t(sc.touch_walls.size() + sc.touch_bucket.size()));
}

}  // namespace loader_dem
