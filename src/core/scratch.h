// The step's derived data (internal): the cell grid, the active lists, the
// per-contact results and the worker pool. Everything here is rebuilt from
// State on demand; the public API hands it around only as Stepper.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "bucket.h"
#include "geometry.h"
#include "loader_dem/model.h"
#include "loader_dem/state.h"
#include "loader_dem/step.h"
#include "parallel.h"

namespace loader_dem {

enum Stage { kStageBucket, kStageNeighbours, kStageContacts, kStageForces,
             kStageIntegrate, kStageSleep, kStageCount };
const char* stage_name(int stage);

// A touching wall or bucket contact found by the contacts stage, in its
// contact frame (pairs go straight to their slots in Scratch::pair_force).
// The search stores the centre's offset from the contact point in (nx, ny)
// and the radius in overlap; to_contact_frames (contacts.cpp) turns them
// into the fields below before anything reads them.
struct Touch {
  int32_t k;         // index into State::wall_pairs or State::bucket_contacts
  double nx, ny;     // unit normal, from j (or the wall) towards i
  double overlap;    // [m]
  double px, py;     // contact point on the wall (wall contacts only) [m]
  // Built in place by emplace_back: a braced Touch is built on the stack
  // and copied in 16-byte pieces, the first spanning the 4-byte store of
  // k, which the CPU cannot forward (the copy waits for the stores).
  Touch(int32_t k_, double nx_, double ny_, double overlap_, double px_, double py_)
      : k(k_), nx(nx_), ny(ny_), overlap(overlap_), px(px_), py(py_) {}
};

// One disc's position [m] and velocity [m/s], packed so that the vector
// pair pass loads a disc with one load and transposes in registers.
struct alignas(32) DiscRow {
  double v[4];  // x, y, vx, vy
};

// Which pair pass runs: the one the rule picks (default), or always one of
// them (benchmarks and tests measure and compare them).
enum class PairPass { kRule, kScalar, kVector };

// The step's speed constants, each measured against its simpler path in
// bench/results/speed_rules.md; the defaults are what every Stepper uses,
// only benchmarks change them. None changes the physics except
// wake_scan_travel (it pads the margin the scan wakes within).
struct Tuning {
  PairPass pair_pass = PairPass::kRule;
  // Pair slots below which the rule runs the scalar pass even where the
  // vector pass pays: fewer slots than fill an AVX-512 vector leave the
  // vector's latency-bound chain as the whole cost, while the scalar
  // pass's slots overlap and skip the law where they do not touch
  // (bench/results/profile.md, "The step when few discs are awake"). 0:
  // the vector pass for any count.
  int64_t scalar_pass_below = 8;
  // Bucket travel before its contact candidates are gathered again [m];
  // 0 gathers every step.
  double bucket_reuse = 1e-3;
  // Bucket travel between two sleep-stage wake scans, as a fraction of
  // sleep.bucket_margin [-]; 0 scans every step.
  double wake_scan_travel = 0.1;
  // Steps between checks for discs falling asleep.
  int sleep_check = 100;
  // Awake fraction from which integrate runs over every disc in vectors
  // (sleepers kept by a select, vectors of sleepers skipped) instead of
  // through the awake list [-]; that loop also ticks the rest clocks
  // between the sleep checks. Above 1: always the list. Measured at the
  // fast and the default profile in bench/results/profile.md ("The
  // vector-over-all rule's threshold").
  double integrate_all_awake = 0.1;
  // Awake fraction below which the vector pair pass packs only the awake
  // discs' rows while the awake list stands (the sleepers' rows keep)
  // [-]; 0: every row every step (bench/results/profile.md, the pair law
  // and the gather).
  double pack_awake_below = 0.5;
  // Speed whose travel in one step is the gap below which an active pair
  // is a slot of the pair pass, the inner skin [m/s]: the slots are built
  // again from the active pairs once a disc has moved half of it (the
  // Verlet rule), so a pair left out cannot touch before then. Smaller
  // skins leave more pairs out but build the slots more often; how often
  // follows a disc's travel per step, so the skin scales with dt: 20 um at
  // dt 1e-5 s, 40 um at the fast profile's 2e-5 s (the sweeps at both dt in
  // bench/results/profile.md, "The neighbour stage"). 0, or a skin of at
  // least the Verlet skin: every active pair is a slot.
  double inner_skin_speed = 2.0;
  // Skip the Verlet list's moved-past test while every disc's travel since
  // the last slot build plus its distance then from its list anchor stays
  // under half the skin (the slots' test measures that travel anyway); the
  // list is rebuilt at the same steps either way (bench/results/profile.md,
  // "The neighbour stage"). false: the test every step.
  bool verlet_bound = true;
  // Awake fraction below which the slots' travel (the neighbour stage's
  // Verlet rule) is measured through the awake list instead of over the
  // vectors of discs that hold an awake one [-]; 0: always the vectors
  // (bench/results/profile.md, "The step when few discs are awake").
  double travel_list_below = 0.15;
};

// The energy budget's view of the step before its laws ran (Model::energy.track):
// what energy_before_contacts and energy_after_contacts copy so that
// energy_after_integrate can evaluate each contact's law again.
struct EnergyScratch {
  std::vector<double> x, y, vx, vy, omega;      // each disc at the step's start [m], [m/s], [rad/s]
  std::vector<double> pair_spring, pair_roll;   // each active pair slot's history before the law [m], [N*m]
  std::vector<double> wall_spring, wall_roll;   // State::wall_pairs' history before the law [m], [N*m]
  std::vector<double> bucket_spring, bucket_roll;  // State::bucket_contacts' (carried over) [m], [N*m]
  double bucket_before = 0;  // tangential spring energy of the bucket contacts before the step [J]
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
  std::vector<PairContact> new_pairs;   // rebuild_lists' buffers (after a rebuild: the lists before it)
  std::vector<WallContact> new_walls;
  // Active lists: what the hot loops iterate.
  std::vector<int32_t> awake;          // awake particles
  std::vector<int32_t> active_pairs;   // State::pairs with an awake member
  std::vector<int32_t> active_walls;   // State::wall_pairs with an awake particle
  // Pair slots: what the pair pass visits. Slot q is State::pairs[slot_pairs[q]],
  // an active pair whose gap was below the inner skin (Tuning::inner_skin_speed)
  // at the last slot build or whose history was not yet cleared; the active pairs left out
  // cannot touch before the next build and hold no history, so the pass
  // would only have zeroed them.
  std::vector<int32_t> slot_pairs;
  std::vector<int32_t> slot_i, slot_j;  // the discs of each slot (hot-loop copy)
  std::vector<int32_t> mixed_slots;     // slots with exactly one sleeper, ascending
  std::vector<double> slot_x, slot_y;   // every disc's position at the last slot build [m]
  // The largest distance of a disc at the last slot build from its list
  // anchor [m]; inf or NaN when unknown (Tuning::verlet_bound).
  double slot_anchor_gap = INFINITY;
  int64_t skin_tests = 0;               // moved_past_skin evaluations (the rest the bound spared)
  int64_t slot_builds = 0;
  int64_t active_builds = 0;            // active lists rebuilt (each also builds the slots)
  // For each awake disc (in `awake` order) its pair slots: entries
  // 2 q + (disc is the pair's j) for slot q, from awake_pair_start[a] to
  // awake_pair_start[a + 1]. The forces stage sums a disc's slots in this
  // fixed order, so the sums are the same for any thread count.
  std::vector<int32_t> awake_pair_start, awake_pair_entry;
  std::vector<int32_t> slot_fill;      // the counting sort's cursors (kept to reuse the memory)
  std::vector<int32_t> awake_index;    // particle -> position in `awake`, -1 asleep
  std::vector<double> awake_mass;      // mass of each awake disc, `awake` order [kg]
  std::vector<double> awake_flag;      // per particle: 1 awake, 0 asleep [-]
  // Narrow phase output.
  // Pair slot q (slot_pairs[q]): the law's force on i (j gets
  // the opposite) and the torques on i and j; zero when not touching.
  struct PairForce {
    double fx, fy;   // [N]
    double ti, tj;   // [N*m]
  };
  std::vector<PairForce> pair_force;
  std::vector<double> pair_fn;         // normal force of each slot, -inf when not touching [N]
  // Every disc's row for the vector pair pass. A sleeper's row does not
  // change while it sleeps, so a step whose awake list equals the one of
  // the last full packing, on the next step of the same state, packs only
  // the awake discs' rows.
  std::vector<DiscRow> disc_rows;
  std::vector<int32_t> rows_awake;     // `awake` when every row was last packed
  int64_t rows_step = -1;              // State::step when the rows were last packed (fully or not)
  int64_t rows_full_packs = 0;         // steps that packed every row
  std::vector<Touch> touch_walls, touch_bucket;
  std::vector<WallContact> next_bucket;
  std::vector<int32_t> near_bucket;    // particles near the bucket (sleep stage scan)
  // Bucket contact candidates: particles_near the bucket's box, padded by
  // the travel after which they are gathered again (contacts.cpp), less
  // those too far from every segment to touch one before then (under the
  // Verlet rule); reused while the grid is unchanged and the bucket has not
  // moved that far.
  std::vector<int32_t> bucket_candidates;
  std::vector<Vec2> bucket_at_candidates;   // bucket outline when gathered [m]
  std::vector<SegmentBound> bucket_bounds;  // reach of each bucket segment this step (contacts stage)
  int64_t grid_builds = 0;                  // cell grids built (candidates follow the grid)
  int64_t candidates_grid = -1;             // grid_builds when gathered
  // Sleep stage wake scan: the bucket outline at the last scan [m]; empty
  // forces a scan.
  std::vector<Vec2> bucket_at_wake_scan;
  std::vector<double> fx, fy, torque;  // accumulated per particle [N], [N*m]
  std::vector<int32_t> wake;           // sleepers to wake at the end of the step
  BucketStep bucket;             // the bucket this step (stage_bucket)
  // Threads: the pool and per-chunk results (chunk c always covers the same range).
  PoolSlot pool;                         // a copy of the scratch starts without one
  int pair_chunks = 0;                   // chunks of the last pair pass
  int64_t pair_touching = -1;            // touching pairs of the last pair pass, -1 before the first
  std::vector<double> chunk_overlap;     // largest pair overlap / smaller radius [-]
  std::vector<int32_t> chunk_touching;   // touching pairs
  std::vector<std::vector<int32_t>> chunk_wake;  // sleepers woken by the pair pass, per chunk
  std::vector<uint8_t> chunk_outside;    // integrate moved a disc out of the domain (or to non-finite)
  // After integrate: some disc it moved is outside Model::domain or not
  // finite (the guard's escaped-disc scan runs only then).
  bool left_domain = false;
  // State::step at which integrate ticked every awake disc's rest clock
  // (the sleep stage then leaves them), -1 when it did not.
  int64_t rest_clocks_step = -1;
  int64_t rebuilds = 0;
  EnergyScratch energy;
  Tuning tuning;
  bool profile = false;
  std::array<double, kStageCount> stage_seconds{};  // filled when profiling [s]
};

// What a Stepper owns.
struct StepperImpl {
  Scratch scratch;
};

}  // namespace loader_dem
