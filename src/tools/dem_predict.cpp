// dem_predict SCENE.yaml --candidates CANDIDATES.yaml --out DIR [--threads N] [--from CHECKPOINT]
//             [--set key=value ...] [--extra-time S] [--max-total-seconds S] [--no-plot]
// Settles the scene's pile once (or loads a checkpoint into it), then runs
// every candidate motion of CANDIDATES.yaml (candidates.h) from that state
// with predict_batch (predict.h), and writes DIR/candidates.csv,
// DIR/<id>/forces.csv (dem_run's columns), DIR/summary.json and
// DIR/candidates.png (scripts/plot_candidates.py). Exit status: 0 ok, 2 bad
// input (scene, candidates, overrides, --out, a candidate the command intake
// refuses, a batch over the budget: nothing is written), 1 a candidate the
// guard stopped (the outputs are written, its guard_ok is false).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "loader_dem/candidates.h"
#include "loader_dem/checkpoint.h"
#include "loader_dem/predict.h"
#include "loader_dem/run_output.h"
#include "loader_dem/safe_file.h"
#include "loader_dem/scene_file.h"
#include "loader_dem/session.h"

namespace {

namespace fs = std::filesystem;
namespace ld = loader_dem;

constexpr const char* kOutputs[] = {"candidates.csv", "summary.json", "candidates.png"};

void usage() {
  std::cerr << "usage: dem_predict SCENE.yaml --candidates CANDIDATES.yaml --out DIR [--threads N]\n"
               "                   [--from CHECKPOINT] [--set key=value]... [--extra-time S]\n"
               "                   [--max-total-seconds S] [--no-plot]\n"
               "  CANDIDATES.yaml: a list of {id: NAME, motion: {motion.* scene keys}} (docs/planning.md)\n"
               "  --threads N            worker threads across candidates, default 1\n"
               "  --from CHECKPOINT      start from a saved state instead of the settled pile\n"
               "  --extra-time S         simulate S seconds past each candidate's end, default 0\n"
               "  --max-total-seconds S  refuse a batch simulating more than S s in all, default 600\n"
               "  --no-plot              skip candidates.png\n"
               "  Exit status: 0 ok, 2 bad input (nothing is written), 1 the guard stopped a candidate\n";
}

bool parse_number(const std::string& flag, const std::string& v, double lo, double* out) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end || !std::isfinite(x) || x < lo) {
    std::cerr << "dem_predict: " << flag << ": expected a number >= " << lo << ", got '" << v << "'\n";
    return false;
  }
  *out = x;
  return true;
}

// --out: a folder (created when missing), never a link; each output and
// each candidate's folder writable. Throws FileError.
void prepare_dir(const std::string& dir, const std::vector<ld::CandidateMotion>& cands) {
  using K = ld::FileError::Kind;
  const ld::PathKind kind = ld::path_kind(dir);
  if (kind == ld::PathKind::kSymlink)
    throw ld::FileError(K::kUnwritable, "--out '" + dir + "' is a symbolic link; give the folder itself");
  if (kind == ld::PathKind::kRegular || kind == ld::PathKind::kOther)
    throw ld::FileError(K::kUnwritable, "--out '" + dir + "' exists and is not a folder");
  std::error_code ec;
  if (kind == ld::PathKind::kMissing && (fs::create_directories(dir, ec), ec))
    throw ld::FileError(K::kUnwritable, "--out: cannot create '" + dir + "': " + ec.message());
  for (const char* name : kOutputs) {
    ld::AtomicFile probe((fs::path(dir) / name).string());
    probe.discard();
  }
  for (const auto& c : cands) {
    const std::string sub = (fs::path(dir) / c.id).string();
    const ld::PathKind k = ld::path_kind(sub);
    if (k != ld::PathKind::kMissing && k != ld::PathKind::kDirectory)
      throw ld::FileError(K::kUnwritable, "--out: '" + sub + "' (candidate '" + c.id + "') exists and is not a folder");
  }
}

nlohmann::ordered_json number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

// The plot script: $LOADER_DEM_PLOT_CANDIDATES, next to this program (where
// it is installed), or the source tree's.
std::string plot_script() {
  if (const char* e = std::getenv("LOADER_DEM_PLOT_CANDIDATES")) return e;
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && fs::exists(self.parent_path() / "plot_candidates.py")) return (self.parent_path() / "plot_candidates.py").string();
#ifdef LOADER_DEM_SOURCE_DIR
  const fs::path src = fs::path(LOADER_DEM_SOURCE_DIR) / "scripts" / "plot_candidates.py";
  if (fs::exists(src)) return src.string();
#endif
  return {};
}

std::string shell_quote(const std::string& s) {
  std::string o = "'";
  for (char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return o + "'";
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path, cand_path, out_dir, from;
  std::vector<std::string> sets;
  double threads = 1, extra = 0, max_total = ld::PredictOptions{}.max_total_seconds;
  bool plot = true;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    const bool has = k + 1 < argc;
    if (a == "--out" && has) out_dir = argv[++k];
    else if (a == "--candidates" && has) cand_path = argv[++k];
    else if (a == "--from" && has) from = argv[++k];
    else if (a == "--set" && has) sets.emplace_back(argv[++k]);
    else if (a == "--threads" && has) {
      if (!parse_number(a, argv[++k], 1, &threads)) return 2;
      if (threads != std::floor(threads) || threads > ld::kMaxPredictThreads) {
        std::cerr << "dem_predict: --threads: expected a whole number 1 to " << ld::kMaxPredictThreads << "\n";
        return 2;
      }
    } else if (a == "--extra-time" && has) {
      if (!parse_number(a, argv[++k], 0, &extra)) return 2;
    } else if (a == "--max-total-seconds" && has) {
      if (!parse_number(a, argv[++k], 0, &max_total)) return 2;
    } else if (a == "--no-plot") plot = false;
    else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else if (!a.empty() && a[0] != '-' && scene_path.empty()) scene_path = a;
    else {
      std::cerr << "dem_predict: unexpected argument '" << a << "'\n";
      usage();
      return 2;
    }
  }
  if (scene_path.empty() || cand_path.empty() || out_dir.empty()) {
    usage();
    return 2;
  }
  ld::remove_temporaries_on_signals();

  // Everything from outside is checked before anything is built or written.
  ld::Scene scene;
  std::string scene_bytes, scene_hash;
  std::vector<ld::CandidateMotion> cands;
  try {
    scene_bytes = ld::read_scene_file(scene_path);
    scene_hash = ld::fnv1a64_text(scene_bytes);
    scene = ld::load_scene_text(scene_bytes, sets);
  } catch (const std::exception& e) {
    std::cerr << "dem_predict: " << scene_path << ": " << e.what() << "\n";
    return 2;
  }
  try {
    cands = ld::load_candidates_file(cand_path, scene_bytes, sets);
  } catch (const std::exception& e) {
    std::cerr << "dem_predict: " << cand_path << ": " << e.what() << "\n";
    return 2;
  }
  for (const auto& c : cands)
    for (const char* name : kOutputs)
      if (c.id == name) {
        std::cerr << "dem_predict: " << cand_path << ": candidate id '" << c.id << "' is an output's name\n";
        return 2;
      }
  for (const std::string& input : {scene_path, cand_path, from})
    for (const char* name : kOutputs)
      if (!input.empty() && ld::same_file(input, out_dir + "/" + name)) {
        std::cerr << "dem_predict: '" << input << "' is --out's " << name << ", which a run replaces\n";
        return 2;
      }
  try {
    prepare_dir(out_dir, cands);
  } catch (const std::exception& e) {
    std::cerr << "dem_predict: " << e.what() << "\n";
    return 2;
  }

  ld::BatchResult batch;
  ld::PreparedScene prepared;
  std::unique_ptr<ld::Session> start;
  try {
    std::cerr << "dem_predict: preparing the scene (settling the pile once for " << cands.size()
              << " candidates)...\n";
    prepared = ld::prepare_scene(scene);
    start = std::make_unique<ld::Session>(prepared, ld::SamplerConfig{1.0 / scene.force_rate, 0.0}, scene.guard);
    if (!from.empty()) start->set_state(ld::load_checkpoint(from, prepared.model));
  } catch (const std::exception& e) {
    std::cerr << "dem_predict: " << (from.empty() ? scene_path : from) << ": " << e.what() << "\n";
    return 2;
  }
  std::vector<ld::Candidate> batch_in;
  ld::PredictOptions opt;
  opt.threads = int(threads);
  opt.extra_time = extra;
  opt.max_total_seconds = max_total;
  for (std::size_t k = 0; k < cands.size(); ++k) {
    ld::Candidate c;
    c.id = cands[k].id;
    try {
      c.command.waypoints = ld::plan_motion(scene, prepared, cands[k].scene).points();
    } catch (const std::exception& e) {
      std::cerr << "dem_predict: candidates[" << k << "] (id '" << c.id << "'): " << e.what() << "\n";
      return 2;
    }
    // The intake's check, before any candidate runs.
    ld::Session probe = *start;
    const std::string why = probe.command(c.command, opt.limits);
    if (!why.empty()) {
      std::cerr << "dem_predict: candidates[" << k << "] (id '" << c.id << "'): key 'motion': " << why << "\n";
      return 2;
    }
    batch_in.push_back(std::move(c));
  }
  std::cerr << "dem_predict: running " << batch_in.size() << " candidates on " << opt.threads << " thread(s)...\n";
  batch = ld::predict_batch(*start, batch_in, opt);
  if (!batch.error.empty()) {
    std::cerr << "dem_predict: " << batch.error << " (--max-total-seconds)\n";
    return 2;
  }

  bool all_ok = true;
  try {
    const double L = prepared.model.bucket.bottom_length();
    const double scale = ld::width_scale(prepared.model);
    std::vector<std::unique_ptr<ld::AtomicFile>> files;
    auto open = [&](const std::string& path) -> std::ostream& {
      files.push_back(std::make_unique<ld::AtomicFile>(path));
      files.back()->out().precision(9);
      return files.back()->out();
    };
    std::ostream& csv = open((fs::path(out_dir) / "candidates.csv").string());
    csv << "id,sim_seconds,wall_seconds,peak_resistive_force_N,mean_resistive_force_N,work_J,payload_kg,"
           "fill_ratio,spilled_kg,max_torque_Nm,guard_ok\n";
    nlohmann::ordered_json rows = nlohmann::ordered_json::array();
    for (std::size_t k = 0; k < batch.candidates.size(); ++k) {
      const ld::CandidateResult& r = batch.candidates[k];
      const ld::ScoopMetrics& m = r.metrics;
      // The motion as commanded (times from the fork), so it can be sent to the live node.
      nlohmann::ordered_json wps = nlohmann::ordered_json::array();
      for (const ld::Waypoint& w : batch_in[k].command.waypoints)
        wps.push_back({number(w.t), number(w.pose.x), number(w.pose.y), number(w.pose.angle)});
      all_ok = all_ok && r.guard_ok && r.error.empty();
      csv << r.id << ',' << r.sim_seconds << ',' << r.wall_seconds << ',' << m.peak_resistive_force << ','
          << m.mean_resistive_force << ',' << m.work << ',' << m.payload << ',' << m.fill_ratio << ','
          << m.spilled_mass << ',' << m.max_torque << ',' << (r.guard_ok ? 1 : 0) << '\n';
      fs::create_directories(fs::path(out_dir) / r.id);
      std::ostream& f = open((fs::path(out_dir) / r.id / "forces.csv").string());
      f << "t,x_over_L,bucket_x,bucket_y,bucket_angle,fx,fy,torque,fx_width,fy_width\n";
      for (const ld::Sample& s : r.samples)
        f << s.time << ',' << s.penetration / L << ',' << s.pose.x << ',' << s.pose.y << ',' << s.pose.angle << ','
          << s.fx << ',' << s.fy << ',' << s.torque << ',' << s.fx * scale << ',' << s.fy * scale << '\n';
      rows.push_back({{"id", r.id},
                      {"sim_seconds", number(r.sim_seconds)},
                      {"wall_seconds", number(r.wall_seconds)},
                      {"peak_resistive_force_N", number(m.peak_resistive_force)},
                      {"mean_resistive_force_N", number(m.mean_resistive_force)},
                      {"work_J", number(m.work)},
                      {"payload_kg", number(m.payload)},
                      {"fill_ratio", number(m.fill_ratio)},
                      {"spilled_kg", number(m.spilled_mass)},
                      {"max_torque_Nm", number(m.max_torque)},
                      {"guard_ok", r.guard_ok},
                      {"guard_message", r.guard.message},
                      {"error", r.error},
                      {"waypoints_t_x_y_angle", wps}});
    }
    nlohmann::ordered_json o;
    o["scene"] = scene_path;
    o["scene_hash"] = scene_hash;
    o["candidates_file"] = cand_path;
    o["from_checkpoint"] = from;
    o["command_line"] = std::vector<std::string>(argv, argv + argc);
    o["overrides"] = sets;
    o["start_time_s"] = number(start->time());
    o["start_hash"] = start->state().hash();
    o["bucket_area_m2"] = number(prepared.model.bucket.area());
    o["bucket_bottom_length_L_m"] = number(L);
    o["candidates"] = rows;
    o["threads"] = batch.threads;
    o["sim_seconds_total"] = number(batch.sim_seconds_total);
    o["wall_seconds"] = number(batch.wall_seconds);
    o["candidate_seconds_per_wall_second"] = number(batch.candidate_seconds_per_wall_second);
    o["cpu_seconds"] = number(batch.cpu_seconds);
    open((fs::path(out_dir) / "summary.json").string())
        << o.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    for (auto& f : files) f->commit();
  } catch (const std::exception& e) {
    std::cerr << "dem_predict: writing the outputs failed: " << e.what() << "\n";
    return 1;
  }
  std::cout << batch.candidates.size() << " candidates, " << batch.sim_seconds_total << " s simulated in "
            << batch.wall_seconds << " s wall on " << batch.threads << " thread(s): "
            << batch.candidate_seconds_per_wall_second << " candidate-seconds per wall second\n"
            << "wrote " << out_dir << "/{candidates.csv,summary.json,<id>/forces.csv}\n";
  if (plot) {
    const std::string script = plot_script();
    if (script.empty()) {
      std::cerr << "dem_predict: warning: plot_candidates.py not found; no candidates.png\n";
    } else if (std::system(("/usr/bin/python3 " + shell_quote(script) + " " + shell_quote(out_dir)).c_str()) != 0) {
      std::cerr << "dem_predict: warning: " << script << " failed; no candidates.png\n";
    }
  }
  for (const auto& r : batch.candidates)
    if (!r.guard_ok) std::cerr << "dem_predict: candidate '" << r.id << "': " << r.guard.message << r.error << "\n";
  return all_ok ? 0 : 1;
}
