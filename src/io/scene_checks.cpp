#include "scene_checks.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include "loader_dem/checkpoint.h"
#include "loader_dem/scene_file.h"

namespace loader_dem {

void check_physical_sizes(const Scene& s) {
  const Domain& d = s.model.domain;
  const double extent = std::max(d.x_max - d.x_min, d.y_max - d.y_min);
  const double cx = 0.5 * (d.x_min + d.x_max), cy = 0.5 * (d.y_min + d.y_max);
  for (std::size_t w = 0; w < s.model.walls.size(); ++w)
    for (const Vec2& q : s.model.walls[w].points)
      if (!(std::abs(q.x() - cx) <= 10 * extent && std::abs(q.y() - cy) <= 10 * extent)) {
        std::ostringstream os;
        os << "point (" << q.x() << ", " << q.y() << ") m lies more than 10 domain sizes (" << 10 * extent
           << " m) from the domain";
        throw SceneError("walls[" + std::to_string(w) + "]", os.str());
      }
  for (const Vec2& q : s.model.bucket.outline.points)
    if (!(std::abs(q.x()) <= extent && std::abs(q.y()) <= extent)) {
      std::ostringstream os;
      os << "point (" << q.x() << ", " << q.y() << ") m: the bucket is larger than the domain (" << extent << " m)";
      throw SceneError("bucket.shape", os.str());
    }
  for (std::size_t i = 0; i < s.particles.size(); ++i) {
    const auto& q = s.particles[i];
    if (!(std::hypot(q[3], q[4]) <= kMaxCheckpointSpeed && std::abs(q[5]) * q[2] <= kMaxCheckpointSpeed)) {
      std::ostringstream os;
      os << "moves faster than " << kMaxCheckpointSpeed << " m/s (|v| or |omega| r)";
      throw SceneError("particles.list[" + std::to_string(i) + "]", os.str());
    }
  }
}

void check_distinct_centres(const Scene& s) {
  std::vector<std::size_t> order(s.particles.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  const auto centre = [&](std::size_t i) { return std::make_pair(s.particles[i][0], s.particles[i][1]); };
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return centre(a) < centre(b) || (centre(a) == centre(b) && a < b);
  });
  for (std::size_t k = 1; k < order.size(); ++k)
    if (centre(order[k]) == centre(order[k - 1]))
      throw SceneError("particles.list[" + std::to_string(order[k]) + "]",
                       "at the same centre as particles.list[" + std::to_string(order[k - 1]) +
                           "]: two discs need distinct centres");
}

}  // namespace loader_dem
