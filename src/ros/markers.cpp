#include "markers.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "conversions.h"
#include "loader_dem/pile.h"
#include "loader_dem/step.h"
#include "names.h"

namespace loader_dem {

namespace {

std_msgs::ColorRGBA rgba(const float c[3], float a = 1.0f) {
  std_msgs::ColorRGBA out;
  out.r = c[0];
  out.g = c[1];
  out.b = c[2];
  out.a = a;
  return out;
}

visualization_msgs::Marker base(const MarkerSnapshot& s, const MarkerStyle& st, const char* ns, int id,
                                int type) {
  visualization_msgs::Marker m;
  m.header.stamp = s.stamp;
  m.header.frame_id = st.frame;
  m.ns = ns;
  m.id = id;
  m.type = type;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = 1.0;
  m.color.a = 1.0;
  return m;
}

}  // namespace

MarkerSnapshot take_snapshot(const Model& model, const State& st, const ros::Time& stamp, double fx,
                             double fz) {
  MarkerSnapshot s;
  s.stamp = stamp;
  s.x = st.x;
  s.y = st.y;
  s.radius = st.radius;
  s.asleep = st.asleep;
  s.speed.resize(st.x.size());
  for (std::size_t i = 0; i < st.x.size(); ++i) s.speed[i] = std::hypot(st.vx[i], st.vy[i]);
  s.bucket = st.bucket;
  s.has_bucket = model.has_bucket;
  s.shape = model.bucket;
  s.walls = model.walls;
  s.force_x = fx;
  s.force_z = fz;
  return s;
}

std::vector<Vec2> pile_surface(const std::vector<double>& x, const std::vector<double>& y,
                               const std::vector<double>& r) {
  std::vector<Vec2> out;
  if (x.empty()) return out;
  double lo = x[0] - r[0], hi = x[0] + r[0], mean_r = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    lo = std::min(lo, x[i] - r[i]);
    hi = std::max(hi, x[i] + r[i]);
    mean_r += r[i];
  }
  mean_r /= double(x.size());
  const double w = 2.0 * mean_r;
  const int n = std::max(1, int(std::ceil((hi - lo) / w)));
  const std::vector<double> top = column_tops(x, y, r, lo, w, n);
  for (int c = 0; c < n; ++c)
    if (std::isfinite(top[c])) out.emplace_back(lo + (c + 0.5) * w, top[c]);
  return out;
}

visualization_msgs::MarkerArray build_markers(const MarkerSnapshot& s, const MarkerStyle& st) {
  namespace n = names;
  using visualization_msgs::Marker;
  visualization_msgs::MarkerArray out;

  // Particles: a SPHERE_LIST takes one size, so discs are grouped by radius
  // (to 0.1 mm). A polydisperse pile gets one list per size class.
  std::map<long, std::vector<std::size_t>> by_size;
  for (std::size_t i = 0; i < s.x.size(); ++i) by_size[std::lround(s.radius[i] * 1e4)].push_back(i);
  int id = 0;
  for (const auto& group : by_size) {
    Marker m = base(s, st, n::kMarkerNsParticles, id++, Marker::SPHERE_LIST);
    m.scale.x = m.scale.y = m.scale.z = 2.0 * s.radius[group.second.front()];
    for (std::size_t i : group.second) {
      m.points.push_back(conv::point(s.x[i], s.y[i]));
      if (s.asleep.size() == s.x.size() && s.asleep[i]) {
        m.colors.push_back(rgba(kColourAsleep));
      } else {
        const float t = float(std::min(1.0, s.speed[i] / st.speed_max));
        const float c[3] = {kColourSlow[0] + t * (kColourFast[0] - kColourSlow[0]),
                            kColourSlow[1] + t * (kColourFast[1] - kColourSlow[1]),
                            kColourSlow[2] + t * (kColourFast[2] - kColourSlow[2])};
        m.colors.push_back(rgba(c));
      }
    }
    out.markers.push_back(m);
  }
  // Size classes that vanished since the last message (particles removed).
  for (int k = id; k < id + 4; ++k) {
    Marker del = base(s, st, n::kMarkerNsParticles, k, Marker::SPHERE_LIST);
    del.action = Marker::DELETE;
    out.markers.push_back(del);
  }

  if (s.has_bucket) {
    Marker b = base(s, st, n::kMarkerNsBucket, 0, Marker::LINE_STRIP);
    b.scale.x = 0.004;
    const float cyan[3] = {0.2f, 0.85f, 1.0f};
    b.color = rgba(cyan);
    for (const Vec2& p : bucket_world(s.shape, s.bucket)) b.points.push_back(conv::point(p));
    out.markers.push_back(b);

    Marker f = base(s, st, n::kMarkerNsForce, 0, Marker::ARROW);
    f.scale.x = 0.004;  // shaft diameter
    f.scale.y = 0.009;  // head diameter
    f.scale.z = 0.012;  // head length
    const float green[3] = {0.3f, 1.0f, 0.3f};
    f.color = rgba(green);
    const double tip_x = s.bucket.x + s.force_x * st.force_scale, tip_z = s.bucket.y + s.force_z * st.force_scale;
    f.points.push_back(conv::point(s.bucket.x, s.bucket.y));
    f.points.push_back(conv::point(tip_x, tip_z));
    // A scale times a force past a double's range: no arrow rather than inf.
    if (!std::isfinite(tip_x) || !std::isfinite(tip_z)) {
      f.points.clear();
      f.action = Marker::DELETE;
    }
    out.markers.push_back(f);
  }

  Marker surf = base(s, st, n::kMarkerNsSurface, 0, Marker::LINE_STRIP);
  surf.scale.x = 0.002;
  const float white[3] = {0.95f, 0.95f, 0.95f};
  surf.color = rgba(white, 0.8f);
  for (const Vec2& p : pile_surface(s.x, s.y, s.radius)) surf.points.push_back(conv::point(p));
  if (surf.points.size() < 2) surf.action = Marker::DELETE;
  out.markers.push_back(surf);

  Marker walls = base(s, st, n::kMarkerNsWalls, 0, Marker::LINE_LIST);
  walls.scale.x = 0.004;
  const float grey[3] = {0.7f, 0.7f, 0.7f};
  walls.color = rgba(grey);
  for (const auto& w : s.walls)
    for (int k = 0; k < w.segments(); ++k) {
      walls.points.push_back(conv::point(w.points[k]));
      walls.points.push_back(conv::point(w.points[k + 1]));
    }
  if (walls.points.empty()) walls.action = Marker::DELETE;
  out.markers.push_back(walls);
  return out;
}

}  // namespace loader_dem
