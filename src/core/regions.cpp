#include "loader_dem/regions.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

namespace loader_dem {

const char* phase_name(ScoopPhase p) { return p == ScoopPhase::kPenetration ? "penetration" : "lift"; }

DiscSnapshot take_snapshot(const State& s) {
  DiscSnapshot d;
  d.time = s.time;
  d.bucket = s.bucket;
  d.id = s.id;
  d.x = s.x;
  d.y = s.y;
  d.radius = s.radius;
  return d;
}

int classify_disc(ScoopPhase phase, double dx, double dy, double bx, double by, double d,
                  const RegionParams& p) {
  const double moved = std::hypot(dx, dy);
  if (!(moved >= p.still_d * d)) return 3;  // NaN counts as still: never a moving region
  if (std::hypot(dx - bx, dy - by) <= p.follow_d * d) return 1;
  const double b = std::hypot(bx, by);
  if (b > 0) {
    const double c = (dx * bx + dy * by) / (moved * b);
    if (c >= std::cos(p.follow_angle_deg * M_PI / 180.0)) return 1;
  }
  if (phase == ScoopPhase::kPenetration ? dy > 0 : dy < 0) return 2;
  return 0;
}

std::vector<DiscRegion> classify_regions(ScoopPhase phase, const DiscSnapshot& from, const DiscSnapshot& to,
                                         const RegionParams& params) {
  const double bx = to.bucket.x - from.bucket.x, by = to.bucket.y - from.bucket.y;
  std::vector<DiscRegion> out;
  out.reserve(to.id.size());
  // Ids increase along both arrays (state.h): one merge pass matches them.
  std::size_t j = 0;
  for (std::size_t i = 0; i < to.id.size(); ++i) {
    while (j < from.id.size() && from.id[j] < to.id[i]) ++j;
    if (j == from.id.size() || from.id[j] != to.id[i]) continue;
    DiscRegion r;
    r.id = to.id[i];
    r.x = to.x[i];
    r.y = to.y[i];
    r.radius = to.radius[i];
    r.dx = to.x[i] - from.x[j];
    r.dy = to.y[i] - from.y[j];
    r.region = classify_disc(phase, r.dx, r.dy, bx, by, 2.0 * r.radius, params);
    out.push_back(r);
  }
  return out;
}

RegionCounts count_regions(const std::vector<DiscRegion>& regions) {
  RegionCounts c;
  for (const DiscRegion& r : regions) {
    const int k = std::clamp(r.region, 0, 3);
    ++c.count[k];
    c.area[k] += M_PI * r.radius * r.radius;
  }
  return c;
}

FailurePlane fit_failure_plane(const std::vector<DiscRegion>& regions, const BucketPose& tip,
                               const RegionParams& params) {
  FailurePlane f;
  f.tip = tip;
  if (regions.empty()) {
    f.note = "no discs";
    return f;
  }
  double dsum = 0;
  for (const DiscRegion& r : regions) dsum += 2.0 * r.radius;
  const double d = dsum / double(regions.size());
  // Per band: the foremost moving disc ahead of the tip, then the nearest
  // still disc ahead of that one.
  struct Band {
    double mx = -std::numeric_limits<double>::infinity(), my = 0;
    double sx = std::numeric_limits<double>::infinity(), sy = 0;
  };
  std::map<long, Band> bands;
  for (const DiscRegion& r : regions) {
    if (!(r.y >= tip.y) || !(r.x >= tip.x) || !std::isfinite(r.x)) continue;
    if (r.region != 1 && r.region != 2) continue;
    Band& b = bands[long(std::floor((r.y - tip.y) / d))];
    if (r.x > b.mx) { b.mx = r.x; b.my = r.y; }
  }
  for (const DiscRegion& r : regions) {
    if (r.region != 3 || !(r.y >= tip.y) || !std::isfinite(r.x)) continue;
    auto it = bands.find(long(std::floor((r.y - tip.y) / d)));
    if (it == bands.end()) continue;
    Band& b = it->second;
    if (r.x > b.mx && r.x < b.sx) { b.sx = r.x; b.sy = r.y; }
  }
  for (const auto& kv : bands) {
    const Band& b = kv.second;
    if (std::isfinite(b.sx)) f.points.emplace_back(0.5 * (b.mx + b.sx), 0.5 * (b.my + b.sy));
  }
  if (f.points.size() < 3) {
    std::ostringstream os;
    os << "only " << f.points.size() << " boundary points ahead of the tip (3 needed)";
    f.note = os.str();
    return f;
  }
  // Total least squares through the tip: the principal axis of the points
  // taken from the tip.
  double sxx = 0, sxy = 0, syy = 0;
  for (const Vec2& q : f.points) {
    const double x = q.x() - tip.x, y = q.y() - tip.y;
    sxx += x * x; sxy += x * y; syy += y * y;
  }
  const double phi = 0.5 * std::atan2(2.0 * sxy, sxx - syy);
  double ux = std::cos(phi), uy = std::sin(phi);
  if (uy < 0 || (uy == 0 && ux < 0)) { ux = -ux; uy = -uy; }
  double sq = 0;
  for (const Vec2& q : f.points) {
    const double x = q.x() - tip.x, y = q.y() - tip.y;
    const double perp = -uy * x + ux * y;
    sq += perp * perp;
    f.length = std::max(f.length, ux * x + uy * y);
  }
  f.found = true;
  f.angle_deg = std::atan2(uy, ux) * 180.0 / M_PI;
  f.residual = std::sqrt(sq / double(f.points.size()));
  f.line = f.residual <= params.plane_residual_d * d;
  if (!f.line) {
    std::ostringstream os;
    os << "not a line: rms residual " << f.residual << " m exceeds " << params.plane_residual_d
       << " mean diameters";
    f.note = os.str();
  }
  return f;
}

}  // namespace loader_dem
