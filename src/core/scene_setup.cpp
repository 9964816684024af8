#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "loader_dem/scene.h"

namespace loader_dem {

namespace {

ScoopPlan make_plan(const Scene& scene, double alpha_deg, double toe_x, double leftmost, double bucket_area) {
  ScoopPlan plan;
  plan.alpha = alpha_deg * M_PI / 180.0;
  plan.toe_x = toe_x;
  plan.floor_y = scene.pile.floor_y;
  plan.theta = scene.lift_angle_deg * M_PI / 180.0;
  plan.penetration_speed = scene.penetration_speed;
  plan.lift_speed = scene.lift_speed;
  plan.start_x = leftmost - scene.start_gap;
  plan.depth = scene.depth > 0 ? scene.depth : depth_for_area(bucket_area, plan.alpha, plan.theta);
  return plan;
}

}  // namespace

double planned_duration(const Scene& scene) {
  if (scene.duration > 0) return scene.duration;
  if (!scene.model.has_bucket) return 0.0;
  switch (scene.motion) {
    case MotionKind::kWaypoints: return Trajectory(scene.waypoints).end_time();
    case MotionKind::kNone: return 0.0;
    case MotionKind::kScoop: break;
  }
  double leftmost = scene.pile.toe_x;
  if (!scene.use_pile)
    for (const auto& q : scene.particles) leftmost = std::min(leftmost, q[0] - q[2]);
  return scoop_trajectory(make_plan(scene, scene.pile.slope_deg, scene.pile.toe_x, leftmost,
                                    scene.model.bucket.area()))
      .end_time();
}

PreparedScene prepare_scene(const Scene& scene) {
  PreparedScene out;
  out.model = scene.model;
  Model& model = out.model;
  State& st = out.state;
  const double floor_y = scene.pile.floor_y;
  double back = pile_back_x(scene.pile);
  if (scene.walls_auto) {
    const double top = floor_y + 2.0 * pile_height(scene.pile) + 0.1;
    model.walls = {Polyline{{Vec2(model.domain.x_min, floor_y), Vec2(back, floor_y), Vec2(back, top)}}};
  }

  // Particles are placed and settled without the bucket in the way.
  Model settle_model = model;
  settle_model.has_bucket = false;
  settle_model.sleep.enabled = false;
  st.bucket = st.bucket_prev = BucketPose{model.domain.x_min - 10.0, floor_y - 10.0, 0.0};
  if (scene.use_pile) {
    out.pile = generate_pile(settle_model, scene.pile, st);
  } else {
    for (const auto& p : scene.particles) st.add_particle(model, p[0], p[1], p[2], p[3], p[4], p[5]);
  }
  // Every state holds masses from the run's model (the same material).
  for (int i = 0; i < st.size(); ++i) {
    st.inv_mass[i] = 1.0 / model.mass(st.radius[i]);
    st.inv_inertia[i] = 1.0 / model.inertia(st.radius[i]);
  }
  // A listed start with overlaps beyond a few % of a radius would explode on
  // the first step: push the discs apart first (positions only).
  if (!scene.use_pile) out.relax = relax_overlaps(settle_model, st);

  // Discs the settling carried out of the domain (no floor under them, say)
  // are removed on the first step: a start that loses too many is no run.
  const Domain& d = model.domain;
  int outside = 0;
  for (int i = 0; i < st.size(); ++i)
    if (!(st.x[i] >= d.x_min && st.x[i] <= d.x_max && st.y[i] >= d.y_min && st.y[i] <= d.y_max)) ++outside;
  if (st.size() == 0 || outside == st.size() || outside > scene.max_removed_fraction * st.size())
    throw std::invalid_argument(
        std::to_string(outside) + " of " + std::to_string(st.size()) +
        " discs lie outside the domain before the first step (is there a floor under them? walls, domain.*), "
        "more than guard.max_removed_fraction allows: the run would mean nothing");

  const bool measured = scene.use_pile && out.pile.slope_deg > 0.5;
  const double toe_x = measured ? out.pile.toe_x : scene.pile.toe_x;
  double leftmost = toe_x;
  for (int i = 0; i < st.size(); ++i) leftmost = std::min(leftmost, st.x[i] - st.radius[i]);
  out.plan = make_plan(scene, measured ? out.pile.slope_deg : scene.pile.slope_deg, toe_x, leftmost,
                       model.bucket.area());
  ScoopPlan& plan = out.plan;

  switch (scene.motion) {
    case MotionKind::kScoop: out.trajectory = scoop_trajectory(plan); break;
    case MotionKind::kWaypoints: out.trajectory = Trajectory(scene.waypoints); break;
    case MotionKind::kNone:
      out.trajectory = Trajectory(std::vector<Waypoint>{{0.0, {plan.start_x, floor_y, 0.0}}});
      break;
  }
  if (!model.has_bucket) out.trajectory = Trajectory(std::vector<Waypoint>{{0.0, st.bucket}});
  st.bucket = st.bucket_prev = out.trajectory.pose_at(0.0);
  st.time = 0.0;
  st.step = 0;
  out.duration = scene.duration > 0 ? scene.duration : out.trajectory.end_time();
  return out;
}

}  // namespace loader_dem

namespace loader_dem {

Trajectory plan_motion(const Scene& base, const PreparedScene& p, const Scene& motion) {
  if (!p.model.has_bucket) return p.trajectory;
  switch (motion.motion) {
    case MotionKind::kWaypoints: return Trajectory(motion.waypoints);
    case MotionKind::kNone:
      return Trajectory(std::vector<Waypoint>{{0.0, {p.plan.start_x, p.plan.floor_y, 0.0}}});
    case MotionKind::kScoop: break;
  }
  const double alpha_deg = p.plan.alpha * 180.0 / M_PI;
  if (!(motion.lift_angle_deg > alpha_deg))
    throw std::invalid_argument("motion.lift_angle_deg " + std::to_string(motion.lift_angle_deg) +
                                " deg does not exceed the settled pile's slope " + std::to_string(alpha_deg) +
                                " deg");
  // prepare_scene put the start base.start_gap before the leftmost disc.
  const double leftmost = p.plan.start_x + base.start_gap;
  ScoopPlan plan = make_plan(motion, alpha_deg, p.plan.toe_x, leftmost, p.model.bucket.area());
  plan.floor_y = p.plan.floor_y;
  return scoop_trajectory(plan);
}

}  // namespace loader_dem
