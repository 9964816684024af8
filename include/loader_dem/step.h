// One explicit time step as a pipeline of named stages. Each stage reads the
// const Model, updates State, and uses Scratch for derived data:
//
//   bucket     -> move the prescribed bucket to its pose at t + dt
//   neighbours -> Verlet pair list from a cell grid, rebuilt on skin crossing
//   contacts   -> overlapping pairs and disc-wall contacts, history carried over;
//                 pairs evaluate their contact law where they are found (one
//                 pass over the candidates), into one slot per active pair
//   forces     -> per-disc sums of the pair slots, wall and bucket contact
//                 laws, gravity, air drag; reaction on the bucket
//   integrate  -> semi-implicit (symplectic) Euler
//   sleep      -> resting discs far from the bucket stop being integrated
//
// Integrator: semi-implicit Euler, v += a dt then x += v dt. With positions and
// velocities read as staggered by dt/2 it is the leapfrog / central difference
// scheme of Cundall & Strack that DEM codes use: symplectic (no secular energy
// drift in conservative collisions), second order in position, one force
// evaluation per step, and stable for dt < 2/omega_n.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "loader_dem/model.h"
#include "loader_dem/parallel.h"
#include "loader_dem/state.h"

namespace loader_dem {

enum Stage { kStageBucket, kStageNeighbours, kStageContacts, kStageForces,
             kStageIntegrate, kStageSleep, kStageCount };
const char* stage_name(int stage);

// A touching wall or bucket contact found by the contacts stage, in its
// contact frame (pairs go straight to their slots in Scratch::pair_force).
struct Touch {
  int32_t k;         // index into State::wall_pairs or State::bucket_contacts
  double nx, ny;     // unit normal, from j (or the wall) towards i
  double overlap;    // [m]
  double px, py;     // contact point on the wall (wall contacts only) [m]
};

// Cell grid, active lists and buffers: all derived from State and rebuilt on
// demand. A Scratch follows one state's history; stepping a different state
// (a loaded checkpoint, a copy) is detected by the step counter and resets it.
struct Scratch {
  int64_t last_step = -1;     // State::step after the last step taken with this scratch
  bool grid_valid = false;    // cell grid matches State::anchor_x/y
  bool lists_valid = false;   // awake / active lists match State::asleep
  // Cell grid over the list anchors: cell size 2 r_max + skin.
  double grid_x0 = 0, grid_y0 = 0, cell = 1;  // [m]
  int grid_nx = 0, grid_ny = 0;
  double r_max = 0;                            // [m]
  std::vector<int32_t> cell_head, cell_next;
  // Active lists: what the hot loops iterate.
  std::vector<int32_t> awake;          // awake particles
  std::vector<int32_t> active_pairs;   // State::pairs with an awake member
  std::vector<int32_t> active_walls;   // State::wall_pairs with an awake particle
  std::vector<int32_t> active_i, active_j;  // the discs of each active pair (hot-loop copy)
  std::vector<int32_t> mixed_pairs;    // active slots with exactly one sleeper, ascending
  // For each awake disc (in `awake` order) its active pairs: entries
  // 2 q + (disc is the pair's j) for slot q, from awake_pair_start[a] to
  // awake_pair_start[a + 1]. The forces stage sums a disc's slots in this
  // fixed order, so the sums are the same for any thread count.
  std::vector<int32_t> awake_pair_start, awake_pair_entry;
  std::vector<int32_t> awake_index;    // particle -> position in `awake`, -1 asleep
  std::vector<double> awake_mass;      // mass of each awake disc, `awake` order [kg]
  // Narrow phase output.
  // Pair slot q belongs to active_pairs[q]: the law's force on i (j gets
  // the opposite) and the torques on i and j; zero when not touching.
  // Float slots under numerics.contact_precision = float. 32 bytes for
  // double: the per-disc sums read each slot twice.
  template <class Real>
  struct PairSlot {
    Real fx, fy;   // [N]
    Real ti, tj;   // [N*m]
  };
  using PairForce = PairSlot<double>;
  std::vector<PairSlot<double>> pair_force;
  std::vector<PairSlot<float>> pair_force_f;
  std::vector<double> pair_spring;     // tangential spring of each slot, this step [m]
  std::vector<double> pair_fn;         // normal force of each slot, -inf when not touching [N]
  std::vector<Touch> touch_walls, touch_bucket;
  std::vector<WallContact> next_bucket;
  std::vector<int32_t> near_bucket;    // particles near the bucket (sleep stage scan)
  // Bucket contact candidates: particles_near the bucket's box, padded by
  // the travel after which they are gathered again (contacts.cpp), reused
  // while the grid is unchanged and the bucket has not moved that far.
  std::vector<int32_t> bucket_candidates;
  std::vector<Vec2> bucket_at_candidates;   // bucket outline when gathered [m]
  int64_t grid_builds = 0;                  // cell grids built (candidates follow the grid)
  int64_t candidates_grid = -1;             // grid_builds when gathered
  // Sleep stage wake scan: the bucket outline at the last scan [m]; empty
  // forces a scan.
  std::vector<Vec2> bucket_at_wake_scan;
  std::vector<double> fx, fy, torque;  // accumulated per particle [N], [N*m]
  std::vector<int32_t> wake;           // sleepers to wake at the end of the step
  std::vector<Vec2> bucket_now;  // bucket outline this step [m]
  std::vector<std::pair<int32_t, int32_t>> segment_of;  // static segment -> (wall, local segment)
  // Threads: the pool and per-chunk results (chunk c always covers the same range).
  std::unique_ptr<WorkerPool> pool;
  int pair_chunks = 0;                   // chunks of the last pair pass
  int64_t pair_touching = -1;            // touching pairs of the last pair pass, -1 before the first
  std::vector<double> chunk_overlap;     // largest pair overlap / smaller radius [-]
  std::vector<int32_t> chunk_touching;   // touching pairs
  std::vector<std::vector<int32_t>> chunk_wake;  // sleepers woken by the pair pass, per chunk
  int64_t rebuilds = 0;
  bool profile = false;
  std::array<double, kStageCount> stage_seconds{};  // filled when profiling [s]
};

// The scratch's pool when `model` asks for threads and `work` items justify
// them, else nullptr (run serially).
WorkerPool* pool_for(const Model& model, Scratch& scratch, size_t work);

// Runs fn(chunk, begin, end) over [0, n): in parallel chunks on the pool
// when pool_for gives one, else as chunk 0 alone. Returns the chunk count;
// the per-chunk vectors of the scratch hold at least that many entries.
int for_chunks(const Model& model, Scratch& scratch, int64_t n,
               const std::function<void(int, int64_t, int64_t)>& fn);

// What one step reports.
struct StepReport {
  double fx = 0, fy = 0;  // force of the particles ON the bucket, slice [N]
  double torque = 0;      // its torque about the bucket tip [N*m]
  int contacts = 0;       // active particle-particle + particle-wall contacts
  int bucket_contacts = 0;
  int awake = 0;          // integrated particles
  double max_overlap_ratio = 0;  // largest overlap / smaller radius [-]
};

// Bucket outline in the pile frame at `pose`.
std::vector<Vec2> bucket_world(const BucketShape& shape, const BucketPose& pose);
void bucket_world(const BucketShape& shape, const BucketPose& pose, std::vector<Vec2>& out);

// Advances state by model.dt, moving the bucket to `bucket_next`.
StepReport step(const Model& model, State& state, Scratch& scratch,
                const BucketPose& bucket_next);

// The stages, exposed for tests and profiling.
void stage_bucket(const Model&, State&, const BucketPose& next);
void stage_neighbours(const Model&, State&, Scratch&);
void stage_contacts(const Model&, State&, Scratch&);
void stage_forces(const Model&, State&, Scratch&, StepReport&);
void stage_integrate(const Model&, State&, Scratch&);
void stage_sleep(const Model&, State&, Scratch&);

// Bounding box [x0, x1] x [y0, y1] of a polyline's vertices [m].
struct Box { double x0, x1, y0, y1; };
Box bounding_box(const std::vector<Vec2>& pts);

// Particles whose list-anchor cell lies within `margin` [m] of the box
// [x0, x1] x [y0, y1] (plus the largest radius and half the skin), sorted.
void particles_near(const Model& model, const State& state, const Scratch& scratch, double x0,
                    double x1, double y0, double y1, double margin, std::vector<int32_t>& out);

// Total kinetic energy (translation + rotation) of the awake discs [J].
double kinetic_energy(const State& state);

}  // namespace loader_dem
