// The pile's regions during a scoop, measured (docs/science.md): every disc
// is classified over a phase from its displacement relative to the ground
// and to the bucket, and the boundary between the moving discs and the
// still ones ahead of the tip is fitted as the failure plane.
//
// Regions, per phase (the seed paper's three, figures 3, 4, 7, 8):
//   3  still: moved less than still_d diameters.
//   1  with the bucket: its displacement is within follow_d diameters of
//      the bucket tip's (carried), or points within follow_angle_deg of the
//      tip's direction (pushed along).
//   2  the paper's second region: penetration, moving upward (sliding up
//      the failure plane); lift, moving downward (sliding down towards the
//      bottom plate).
//   0  other: moved, but neither with the bucket nor in the phase's
//      direction (e.g. rolling down the slope during penetration).
// Thresholds are in units of each disc's own diameter.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "loader_dem/model.h"
#include "loader_dem/state.h"

namespace loader_dem {

struct RegionParams {
  double still_d = 0.5;            // below this displacement a disc is still (region 3) [diameters]
  double follow_d = 1.0;           // displacement within this of the bucket's: region 1 [diameters]
  double follow_angle_deg = 15.0;  // or direction within this of the bucket's: region 1 [deg]
  double plane_residual_d = 1.0;   // failure-plane rms residual above this: not a line [diameters]
};

enum class ScoopPhase { kPenetration, kLift };
const char* phase_name(ScoopPhase p);  // "penetration", "lift"

// The discs of a state at one time, by stable id.
struct DiscSnapshot {
  double time = 0;            // [s]
  BucketPose bucket;          // tip pose then
  std::vector<int32_t> id;    // increasing [-]
  std::vector<double> x, y;   // centres [m]
  std::vector<double> radius;  // [m]
};
DiscSnapshot take_snapshot(const State& s);

struct DiscRegion {
  int32_t id = 0;
  int region = 0;       // 0 other, 1, 2, 3 (above)
  double x = 0, y = 0;  // centre at the phase's end [m]
  double radius = 0;    // [m]
  double dx = 0, dy = 0;  // displacement over the phase [m]
};

// The region of one disc of diameter d [m] that moved (dx, dy) [m] while the
// tip moved (bx, by) [m].
int classify_disc(ScoopPhase phase, double dx, double dy, double bx, double by, double d,
                  const RegionParams& params);

// Every disc present in both snapshots, in `to`'s order; the bucket's
// displacement is the tip's from `from` to `to`.
std::vector<DiscRegion> classify_regions(ScoopPhase phase, const DiscSnapshot& from, const DiscSnapshot& to,
                                         const RegionParams& params);

struct RegionCounts {
  std::array<int, 4> count{};    // discs per region 0..3 [-]
  std::array<double, 4> area{};  // their disc area pi r^2 per region [m^2]
};
RegionCounts count_regions(const std::vector<DiscRegion>& regions);

// The boundary between regions 1-2 and region 3 ahead of the tip, fitted as
// a line through the tip. In horizontal bands of one mean diameter from the
// tip's height up, the boundary point is midway between the band's
// foremost moving disc (region 1 or 2, ahead of the tip) and the nearest
// still disc ahead of it; bands without both are skipped. The line through
// the tip minimises the perpendicular distances (total least squares).
struct FailurePlane {
  bool found = false;      // at least 3 boundary points
  bool line = false;       // found and residual <= plane_residual_d mean diameters
  double angle_deg = 0;    // from the horizontal, rising ahead of the tip [deg]
  double residual = 0;     // rms perpendicular distance of the points from the line [m]
  std::vector<Vec2> points;  // boundary points [m]
  BucketPose tip;          // the tip the line goes through
  double length = 0;       // from the tip to the farthest point, along the line [m]
  std::string note;        // why not found or not a line
};
FailurePlane fit_failure_plane(const std::vector<DiscRegion>& regions, const BucketPose& tip,
                               const RegionParams& params);

}  // namespace loader_dem
