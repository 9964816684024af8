// The bucket: outline, box, motion over a step, pose limit, work (bucket.h).
#include "bucket.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "loader_dem/step.h"

namespace loader_dem {

void bounding_box(const std::vector<Vec2>& pts, Box& out) {
  double x0 = pts[0].x(), x1 = x0, y0 = pts[0].y(), y1 = y0;
  for (const Vec2& p : pts) {
    x0 = std::min(x0, p.x()); x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y()); y1 = std::max(y1, p.y());
  }
  out.x0 = x0;
  out.x1 = x1;
  out.y0 = y0;
  out.y1 = y1;
}

namespace {

// The outline at `pose`, given cos and sin of its angle: written in place
// over the vector's old points (no capacity test per point).
void place_outline(const BucketShape& shape, const BucketPose& pose, double c, double s, std::vector<Vec2>& out) {
  const std::vector<Vec2>& pts = shape.outline.points;
  out.resize(pts.size());
  for (size_t k = 0; k < pts.size(); ++k) {
    const Vec2& q = pts[k];
    out[k] = Vec2(pose.x + c * q.x() - s * q.y(), pose.y + s * q.x() + c * q.y());
  }
}

// t for angle a: taken again unless it holds a's bits already.
void cos_sin(double a, BucketStep::Trig& t) {
  if (t.valid && std::memcmp(&a, &t.of, sizeof a) == 0) return;
  t = {true, a, std::cos(a), std::sin(a)};
}

}  // namespace

void bucket_world(const BucketShape& shape, const BucketPose& pose, std::vector<Vec2>& out) {
  place_outline(shape, pose, std::cos(pose.angle), std::sin(pose.angle), out);
}

std::vector<Vec2> bucket_world(const BucketShape& shape, const BucketPose& pose) {
  std::vector<Vec2> out;
  bucket_world(shape, pose, out);
  return out;
}

void update_bucket_step(const Model& model, const State& s, BucketStep& b) {
  b.present = model.has_bucket && model.bucket.outline.segments() > 0;
  if (!b.present) {
    b.outline.clear();
    return;
  }
  cos_sin(s.bucket.angle, b.angle_trig);
  place_outline(model.bucket, s.bucket, b.angle_trig.c, b.angle_trig.s, b.outline);
  bounding_box(b.outline, b.box);
  b.turn = s.bucket.angle - s.bucket_prev.angle;
  cos_sin(-b.turn, b.back_trig);
  b.tip_x = s.bucket.x;
  b.tip_y = s.bucket.y;
  b.prev_x = s.bucket_prev.x;
  b.prev_y = s.bucket_prev.y;
}

BucketPose limit_bucket_pose(const BucketPose& from, const BucketPose& target, double max_move, double max_turn,
                             bool* limited) {
  const double dx = target.x - from.x, dy = target.y - from.y;
  const double da = target.angle - from.angle;
  // Well inside both limits the target stands and its distance is not
  // needed: the margin is far above the rounding of the squares and of
  // hypot, and m2 far above underflow, so this answers as the test below.
  const double m2 = (1.0 - 1e-6) * max_move * max_move;  // [m^2]
  if (max_move > 0 && m2 >= 1e-300 && std::abs(da) <= max_turn && dx * dx + dy * dy <= m2) {
    *limited = false;
    return target;
  }
  const double dist = std::hypot(dx, dy);
  *limited = !(dist <= max_move && std::abs(da) <= max_turn);
  if (!*limited) return target;
  const double u = dist > max_move ? max_move / dist : 1.0;
  BucketPose out{from.x + u * dx, from.y + u * dy, from.angle};
  out.angle += std::clamp(da, -max_turn, max_turn);
  return out;
}

double bucket_work(const State& s, double dt, double fx, double fy, double torque) {
  const double vx = (s.bucket.x - s.bucket_prev.x) / dt, vy = (s.bucket.y - s.bucket_prev.y) / dt;
  const double w = (s.bucket.angle - s.bucket_prev.angle) / dt;
  return -(fx * vx + fy * vy + torque * w) * dt;
}

}  // namespace loader_dem
