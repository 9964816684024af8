// dem_run SCENE.yaml --out DIR [--set key=value ...] [--max-steps N] [--force] [--progress-every S]
// Runs a scene offline (no ROS master) and writes forces.csv, particles.csv
// summary.json, regions.csv and energy.csv; with --engine on LIGGGHTS instead
// (engine_backend.h). Exit status: 0 ok, 2 bad input (scene, overrides, --out,
// a run over the step budget; nothing is built), 1 run failure, 3 --engine
// not installed.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "loader_dem/guard.h"
#include "loader_dem/run_output.h"
#include "loader_dem/safe_file.h"
#include "loader_dem/scene_file.h"
#include "engine_backend.h"

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kDefaultMaxSteps = 1e8;
constexpr int kWarmupSteps = 300;

void usage() {
  std::cerr << "usage: dem_run SCENE.yaml --out DIR [--set key=value]... [--max-steps N] [--force]\n"
               "               [--progress-every S]\n"
               "  Keys and defaults: config/paper.yaml\n"
               "  --max-steps N  refuse runs of more than N time steps (settling included), default 1e8\n"
               "  --force        run even above --max-steps, or writing more than 1e8 particles.csv rows\n"
               "  --progress-every S  seconds between progress lines when stderr is not a terminal, default 5\n"
               "  --engine liggghts [--np N] [--dimension 2|3] [--engine-time-limit S]\n"
               "                 run the scene on LIGGGHTS under mpirun -np N (default 1) instead of the own\n"
               "                 engine, read back into the same outputs; deck and logs in DIR/engine/\n"
               "                 (docs/scale-out.md). Exit 3: liggghts or mpirun missing\n"
               "  Exit status: 0 ok, 2 bad input (nothing is built), 1 the run failed\n";
}

std::string duration_text(double s) {
  if (!std::isfinite(s)) return "?";
  char buf[64];
  if (s < 120) std::snprintf(buf, sizeof buf, "%.1f s", s);
  else if (s < 7200) std::snprintf(buf, sizeof buf, "%.1f min", s / 60);
  else if (s < 172800) std::snprintf(buf, sizeof buf, "%.1f h", s / 3600);
  else std::snprintf(buf, sizeof buf, "%.1f days", s / 86400);
  return buf;
}

// Steps a run and its settling take at most, from the scene alone.
struct StepCount {
  double run = 0, settle = 0;
  double total() const { return run + settle; }
};

StepCount planned_steps(const loader_dem::Scene& scene, double run_duration) {
  StepCount c;
  c.run = std::round(run_duration / scene.model.dt);
  if (scene.use_pile) c.settle = std::round(scene.pile.settle_time / scene.model.dt);
  return c;
}

bool over_budget(const StepCount& c, double max_steps, bool force, const char* when) {
  if (!(c.total() > max_steps)) return false;
  std::ostringstream os;
  os.precision(15);
  os << "dem_run: " << when << " the run takes " << c.run << " steps";
  if (c.settle > 0) os << " plus up to " << c.settle << " settling the pile";
  os << ", more than --max-steps " << max_steps;
  if (force) {
    std::cerr << os.str() << "; running anyway (--force)\n";
    return false;
  }
  std::cerr << os.str() << " (time.duration, time.dt, the motion's speeds and waypoints set it); "
            << "pass --force to run it anyway, or raise --max-steps\n";
  return true;
}

// Progress on stderr: a bar redrawn on a terminal, a line every few seconds
// otherwise.
class Progress {
 public:
  Progress(double sim_end, double every)
      : sim_end_(sim_end), every_(every), tty_(isatty(STDERR_FILENO)), start_(Clock::now()), last_(start_) {}
  void operator()(double t, int64_t steps) {
    if ((steps & 255) != 0) return;
    const auto now = Clock::now();
    const double since = std::chrono::duration<double>(now - last_).count();
    if (since < (tty_ ? 0.25 : every_)) return;
    last_ = now;
    const double wall = std::chrono::duration<double>(now - start_).count();
    const double frac = sim_end_ > 0 ? std::min(1.0, t / sim_end_) : 1.0;
    const double eta = frac > 0 ? wall * (1 - frac) / frac : NAN;
    char buf[160];
    if (tty_) {
      const int width = 30, fill = int(frac * width);
      std::string bar(fill, '#');
      bar.resize(width, '-');
      std::snprintf(buf, sizeof buf, "\r[%s] %5.1f %%  t %.3f / %.3f s  ETA %s   ", bar.c_str(), 100 * frac, t,
                    sim_end_, duration_text(eta).c_str());
      std::cerr << buf << std::flush;
      drawn_ = true;
    } else {
      std::snprintf(buf, sizeof buf, "dem_run: %.1f %%  t %.3f / %.3f s  %lld steps  ETA %s\n", 100 * frac, t,
                    sim_end_, (long long)steps, duration_text(eta).c_str());
      std::cerr << buf << std::flush;
    }
  }
  void finish() {
    if (drawn_) std::cerr << "\n";
    drawn_ = false;
  }

 private:
  double sim_end_, every_;
  bool tty_;
  Clock::time_point start_, last_;
  bool drawn_ = false;
};

// Wall time per step from a short run on a copy of the prepared state [s].
double warmup_per_step(const loader_dem::Scene& scene, const loader_dem::PreparedScene& prepared) {
  loader_dem::State copy = prepared.state;
  loader_dem::GuardedStepper stepper(prepared.model, scene.guard);
  // The first steps build the neighbour lists and grow the buffers: untimed.
  stepper.advance(copy, copy.time + kWarmupSteps / 3 * prepared.model.dt, prepared.trajectory);
  const int64_t step0 = copy.step;
  const auto t0 = Clock::now();
  stepper.advance(copy, copy.time + kWarmupSteps * prepared.model.dt, prepared.trajectory);
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  const int64_t steps = copy.step - step0;
  return steps > 0 ? wall / double(steps) : NAN;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path, out_dir;
  std::vector<std::string> sets;
  double max_steps = kDefaultMaxSteps;
  double progress_every = 5.0;
  bool force = false;
  loader_dem::EngineOptions engine;
  bool engine_opts = false;  // --np, --dimension or --engine-time-limit given
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if ((a == "--out" || a == "--set") && k + 1 < argc) {
      (a == "--out" ? out_dir : (sets.emplace_back(), sets.back())) = argv[++k];
    } else if (a == "--max-steps" && k + 1 < argc) {
      const std::string v = argv[++k];
      char* end = nullptr;
      max_steps = std::strtod(v.c_str(), &end);
      if (v.empty() || *end || !std::isfinite(max_steps) || max_steps < 1) {
        std::cerr << "dem_run: --max-steps: expected a number of steps >= 1, got '" << v << "'\n";
        return 2;
      }
    } else if (a == "--progress-every" && k + 1 < argc) {
      const std::string v = argv[++k];
      char* end = nullptr;
      progress_every = std::strtod(v.c_str(), &end);
      if (v.empty() || *end || !std::isfinite(progress_every) || progress_every < 0) {
        std::cerr << "dem_run: --progress-every: expected seconds >= 0, got '" << v << "'\n";
        return 2;
      }
    } else if (a == "--engine" && k + 1 < argc) {
      engine.engine = argv[++k];
      if (engine.engine != "liggghts" && engine.engine != "lammps") {
        std::cerr << "dem_run: --engine: expected liggghts or lammps, got '" << engine.engine << "'\n";
        return 2;
      }
    } else if ((a == "--np" || a == "--dimension" || a == "--engine-time-limit") && k + 1 < argc) {
      const std::string v = argv[++k];
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      const bool whole = !v.empty() && !*end && std::isfinite(x) && x == std::floor(x);
      engine_opts = true;
      if (a == "--np" && whole && x >= 1 && x <= loader_dem::EngineOptions::kMaxRanks) {
        engine.np = int(x);
      } else if (a == "--dimension" && (v == "2" || v == "3")) {
        engine.dimension = v == "2" ? 2 : 3;
      } else if (a == "--engine-time-limit" && !v.empty() && !*end && std::isfinite(x) && x > 0 && x <= 1e7) {
        engine.time_limit = x;
      } else {
        std::cerr << "dem_run: " << a << ": expected "
                  << (a == "--np" ? "a whole number of MPI ranks in [1, 4096]"
                      : a == "--dimension" ? "2 or 3" : "seconds in (0, 1e7]")
                  << ", got '" << v << "'\n";
        return 2;
      }
    } else if (a == "--force") {
      force = true;
    } else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else if (!a.empty() && a[0] != '-' && scene_path.empty()) {
      scene_path = a;
    } else {
      std::cerr << "dem_run: unexpected argument '" << a << "'\n";
      usage();
      return 2;
    }
  }
  if (scene_path.empty() || out_dir.empty()) {
    usage();
    return 2;
  }
  if (engine_opts && engine.engine.empty()) {
    std::cerr << "dem_run: --np, --dimension and --engine-time-limit need --engine\n";
    return 2;
  }
  // Oversubscribing a core more than a few times only slows the run and can
  // stall the machine; a larger run belongs on a cluster (the deck runs there as it is).
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  if (!engine.engine.empty() && unsigned(engine.np) > 4 * cores) {
    std::cerr << "dem_run: --np " << engine.np << ": more than 4 ranks per core of this machine (" << cores
              << " cores); run DIR/engine/deck.in under the cluster's mpirun instead (docs/scale-out.md)\n";
    return 2;
  }
  // From here a SIGINT / SIGTERM / SIGHUP removes the outputs' temporaries.
  loader_dem::remove_temporaries_on_signals();

  loader_dem::Scene scene;
  loader_dem::RunInfo info;
  try {
    const std::string bytes = loader_dem::read_scene_file(scene_path);
    info.scene_hash = loader_dem::fnv1a64_text(bytes);
    scene = loader_dem::load_scene_text(bytes, sets);
    // The offline run is where the energy budget is read, so dem_run
    // tallies it unless the scene or an override says energy.track: false.
    // Elsewhere (node, predictor, benchmarks) `program` means off: the
    // tally costs more than a default should (docs/science.md).
    if (scene.energy_track_by_program) scene.model.energy.track = true;
  } catch (const std::exception& e) {
    std::cerr << "dem_run: " << scene_path << ": " << e.what() << "\n";
    return 2;
  }
  info.scene_path = scene_path;
  info.command.assign(argv, argv + argc);
  info.overrides = sets;
  if (!scene.dt_warning.empty()) std::cerr << "dem_run: warning: " << scene.dt_warning << "\n";

  // The step budget, as far as the scene tells it before anything is built.
  const StepCount planned = planned_steps(scene, loader_dem::planned_duration(scene));
  if (over_budget(planned, max_steps, force, "before building:")) return 2;
  // particles.csv's size, as bounded as the steps: a mistyped rate would fill the disk.
  const std::string rows = loader_dem::check_particle_rows(scene, loader_dem::planned_duration(scene),
                                                           loader_dem::kMaxParticleRows);
  if (!rows.empty()) {
    if (!force) {
      std::cerr << "dem_run: " << scene_path << ": " << rows << "; lower it (0 = no snapshots), or pass --force\n";
      return 2;
    }
    std::cerr << "dem_run: " << rows << "; writing them anyway (--force)\n";
  }

  // The previous outputs are removed before the run: never the scene itself.
  for (const char* name : loader_dem::kRunOutputs) {
    if (loader_dem::same_file(scene_path, out_dir + "/" + name)) {
      std::cerr << "dem_run: the scene file '" << scene_path << "' is --out's " << name
                << ", which a run replaces; copy it elsewhere first\n";
      return 2;
    }
  }
  std::string created;  // the folders --out made, removed again by a refusal below
  try {
    created = loader_dem::prepare_output_dir(out_dir);
  } catch (const std::exception& e) {
    std::cerr << "dem_run: " << e.what() << "\n";
    return 2;
  }
  // Bad input found after --out was made ready writes nothing either.
  auto refuse = [&] {
    loader_dem::remove_created_dirs(out_dir, created);
    return 2;
  };

  if (!engine.engine.empty()) {
    try {
      const int rc = loader_dem::run_engine(scene, info, out_dir, engine);
      if (rc == 2 || rc == 3) loader_dem::remove_created_dirs(out_dir, created);  // refused before writing
      return rc;
    } catch (const std::invalid_argument& e) {
      std::cerr << "dem_run: " << e.what() << "\n";
      return refuse();
    } catch (const std::exception& e) {
      std::cerr << "dem_run: run failed: " << e.what() << "\n";
      return 1;
    }
  }
  try {
    if (scene.use_pile) {
      std::cerr << "dem_run: building a pile of " << scene.pile.count << " discs and settling it (up to "
                << scene.pile.settle_time << " s simulated, " << (long long)planned.settle << " steps)...\n";
    } else {
      std::cerr << "dem_run: placing " << scene.particles.size() << " listed discs...\n";
    }
    loader_dem::PreparedScene prepared = loader_dem::prepare_scene(scene);
    std::cerr << "dem_run: " << prepared.state.size() << " particles, slope " << prepared.pile.slope_deg
              << " deg, D " << prepared.plan.depth << " m, " << prepared.duration << " s to simulate\n";
    const StepCount exact{std::round(prepared.duration / prepared.model.dt), 0};
    if (over_budget(exact, max_steps, force, "after settling:")) return refuse();
    const double per_step = warmup_per_step(scene, prepared);
    std::cerr << "dem_run: " << (long long)exact.run << " steps of " << prepared.model.dt << " s; about "
              << duration_text(per_step * exact.run) << " of wall time (from " << kWarmupSteps
              << " timed warm-up steps at the start: rough, as discs fall asleep and the bucket fills)\n";
    Progress progress(prepared.duration, progress_every);
    info.progress = [&](double t, int64_t n) { progress(t, n); };
    const auto s = loader_dem::run_scene(scene, prepared, out_dir, info);
    progress.finish();
    std::cout << "particles " << s.particles << "  steps " << s.steps << "  wall " << s.wall_time
              << " s  real-time factor " << s.real_time_factor << "\n"
              << "peak resistive force " << s.peak_resistive_width << " N  mean fx (penetration) "
              << s.mean_fx_width << " N  (force on the bucket, scaled to its width)\n"
              << "wrote " << out_dir << "/{forces.csv,particles.csv,summary.json,regions.csv,energy.csv}\n";
    if (s.guard.recoveries) std::cerr << "dem_run: guard recovered " << s.guard.recoveries << " time(s)\n";
    if (s.failed) {
      std::cerr << "dem_run: " << s.error << "\n";
      return 1;
    }
  } catch (const std::invalid_argument& e) {
    std::cerr << "dem_run: " << e.what() << "\n";
    return refuse();
  } catch (const std::exception& e) {
    std::cerr << "dem_run: run failed: " << e.what() << "\n";
    loader_dem::remove_created_dirs(out_dir, created);  // only what is still empty
    return 1;
  }
  return 0;
}
