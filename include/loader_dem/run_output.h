// The offline run: steps a prepared scene to its end and writes
// forces.csv, particles.csv, summary.json, regions.csv and (energy.track)
// energy.csv into a folder. Files are written
// through AtomicFile (safe_file.h): a temporary in the folder, renamed only
// when the run ends, never through a planted link or over a non-regular
// file; a failed or interrupted run leaves no temporary behind.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "loader_dem/guard.h"
#include "loader_dem/metrics.h"
#include "loader_dem/scene.h"

namespace loader_dem {

struct RunSummary {
  int particles = 0;
  int removed = 0;
  int64_t steps = 0;
  double sim_time = 0;        // [s]
  double wall_time = 0;       // stepping only [s]
  double real_time_factor = 0;  // sim_time / wall_time [-]
  double peak_resistive_width = 0;  // largest -fx (force against the motion), scaled to W [N]
  double peak_fx_width = 0;   // largest |fx| on the bucket, scaled to W [N]
  double mean_fx_width = 0;   // mean fx during penetration, scaled to W [N]
  double peak_fy_width = 0;   // largest |fy| [N]
  double mean_fy_width = 0;   // mean fy during penetration [N]
  double x_over_l_end = 0;    // X/L at the end of penetration [-]
  double mean_awake = 0;      // integrated particles per step, mean [-]
  double mean_contacts = 0;   // touching contacts per step, mean [-]
  int64_t neighbour_rebuilds = 0;  // over the whole run, rollbacks included [-]
  ScoopMetrics metrics;       // the planner's metrics over the run (metrics.h), width-scaled
  GuardStatus guard;          // recoveries, removals, failure
  bool failed = false;        // the guard stopped, or too many discs were lost
  std::string error;          // why, when failed
};

// Where a run came from, for summary.json, and what it reports as it goes.
struct RunInfo {
  std::string scene_path;
  std::string scene_hash;              // of the scene file's bytes, e.g. "fnv1a64:..."
  std::vector<std::string> command;    // the full command line
  std::vector<std::string> overrides;  // the key=value overrides, in order
  // Called after each released step with its sim time [s] and the steps so far.
  std::function<void(double, int64_t)> progress;
};

// The output files of a run in `dir`.
constexpr const char* kRunOutputs[] = {"forces.csv", "particles.csv", "summary.json", "regions.csv", "energy.csv"};

// Makes `dir` ready for a run, before anything is built: refuses a `dir`
// that is a symbolic link or not a folder, creates it if missing, checks
// that each output can be written there (a probe temporary), refuses an
// output name taken by a directory, link or special file, then removes the
// previous run's outputs and stale temporaries, so no file from an earlier
// run is left to be taken for this one. Throws FileError. Returns the
// topmost folder it created ("" when `dir` existed), for remove_created_dirs.
std::string prepare_output_dir(const std::string& dir);

// Removes the folders prepare_output_dir created for `dir` (from `dir` up
// to `created`) while they are empty: a run refused after that check
// leaves no folder behind. Folders that hold anything are left.
void remove_created_dirs(const std::string& dir, const std::string& created);

// Runs the scene; writes into out_dir when it is not empty. A run that loses
// more than scene.max_removed_fraction of its discs (or all) stops there,
// with failed set; its outputs are written up to that point.
RunSummary run_scene(const Scene& scene, PreparedScene& prepared, const std::string& out_dir,
                     const RunInfo& info);
RunSummary run_scene(const Scene& scene, PreparedScene& prepared, const std::string& out_dir,
                     const std::string& scene_path);

// Most particles.csv rows a run writes unless told otherwise (dem_run
// --force, loader_dem.run's max_particle_rows): about 7 GB at the 60 to 80
// bytes of a row, so a mistyped output.particle_rate does not fill the disk [-].
constexpr double kMaxParticleRows = 1e8;

// The rows particles.csv takes for `scene` over `duration` [s]: every disc
// at the start and every 1 / output.particle_rate after.
double particle_rows(const Scene& scene, double duration);

// "" when particle_rows(scene, duration) <= max_rows, else why, naming
// output.particle_rate.
std::string check_particle_rows(const Scene& scene, double duration, double max_rows);

// FNV-1a, 64 bit, of `bytes`, as "fnv1a64:" and 16 hex digits.
std::string fnv1a64_text(const std::string& bytes);

}  // namespace loader_dem
