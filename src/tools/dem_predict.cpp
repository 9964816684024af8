// dem_predict SCENE.yaml --candidates CANDIDATES.yaml --out DIR [--threads N] [--from CHECKPOINT]
//             [--set key=value ...] [--extra-time S] [--max-total-seconds S] [--share-tolerance M]
//             [--no-plot]
// Settles the scene's pile once (or loads a checkpoint into it), then runs
// every candidate motion of CANDIDATES.yaml (candidates.h) from that state
// with predict_batch (predict.h), and writes DIR/candidates.csv,
// DIR/<id>/forces.csv (dem_run's columns), DIR/summary.json and
// DIR/candidates.png (scripts/plot_candidates.py). DIR is new, empty, or a
// previous dem_predict result, which a run replaces as a whole: the outputs
// are written into a temporary sibling folder that then takes DIR's place,
// so DIR holds the old result or the whole new one, never a mix, and a
// folder holding anything dem_predict does not write is refused. Exit
// status: 0 ok, 2 bad input (scene, candidates, overrides, --out, a
// candidate the command intake refuses, a batch over the budget: nothing is
// written), 1 a candidate the guard stopped (the outputs are written, its
// guard_ok is false) or the outputs could not be written (DIR unchanged).
#include <fcntl.h>
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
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
#include "loader_dem/metrics.h"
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
               "                   [--max-total-seconds S] [--share-tolerance M] [--no-plot]\n"
               "  CANDIDATES.yaml: a list of {id: NAME, motion: {motion.* scene keys}} (docs/planning.md)\n"
               "  --threads N            worker threads across candidates, default 1\n"
               "  --from CHECKPOINT      start from a saved state instead of the settled pile\n"
               "  --extra-time S         simulate S seconds past each candidate's end, default 0\n"
               "  --max-total-seconds S  refuse a batch simulating more than S s in all, default 600\n"
               "  --share-tolerance M    share steps while plans agree within M (m, rad), at most 1e-3;\n"
               "                         default 0: only equal waypoints, each result its run alone\n"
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

// Where the outputs go. A folder is a previous result when it holds
// nothing but what a dem_predict run writes: the outputs named in kOutputs
// and, for each candidate id its summary.json lists, a folder holding at
// most forces.csv.
struct OutDir {
  fs::path dir;                    // --out, absolute [-]
  std::vector<fs::path> previous;  // a previous result's files then folders, relative to dir; empty if none
};

constexpr std::size_t kMaxSummaryBytes = std::size_t(64) << 20;  // a previous summary.json [bytes]

// "" when `dir` (an existing folder) is empty or a previous result, whose
// entries go into *entries; else what in it dem_predict did not write.
std::string previous_result(const fs::path& dir, std::vector<fs::path>* entries) {
  entries->clear();
  std::error_code ec;
  std::vector<std::string> names;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    names.push_back(it->path().filename().string());
  if (ec) return "cannot be listed: " + ec.message();
  if (names.empty()) return "";
  std::sort(names.begin(), names.end());
  std::vector<std::string> ids;
  if (std::find(names.begin(), names.end(), "summary.json") == names.end())
    return "holds '" + names[0] + "' and no summary.json of a dem_predict run";
  try {
    const nlohmann::json j =
        nlohmann::json::parse(ld::read_regular_file((dir / "summary.json").string(), kMaxSummaryBytes));
    if (!j.is_object() || !j.contains("candidate_seconds_per_wall_second") || !j.contains("candidates") ||
        !j.at("candidates").is_array())
      return "holds a summary.json that no dem_predict run wrote";
    for (const auto& c : j.at("candidates"))
      if (c.is_object() && c.contains("id") && c.at("id").is_string()) ids.push_back(c.at("id").get<std::string>());
  } catch (const std::exception& e) {
    return "holds a summary.json that no dem_predict run wrote (" + std::string(e.what()) + ")";
  }
  std::vector<fs::path> dirs;
  for (const std::string& n : names) {
    const std::string path = (dir / n).string();
    const ld::PathKind kind = ld::path_kind(path);
    const bool output = std::find(std::begin(kOutputs), std::end(kOutputs), n) != std::end(kOutputs);
    const bool id = ld::check_plain_name(n).empty() && std::find(ids.begin(), ids.end(), n) != ids.end();
    if (output && kind == ld::PathKind::kRegular) {
      entries->push_back(n);
    } else if (id && kind == ld::PathKind::kDirectory) {
      for (fs::directory_iterator it(path, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string f = it->path().filename().string();
        if (f != "forces.csv" || ld::path_kind(it->path().string()) != ld::PathKind::kRegular)
          return "holds '" + (fs::path(n) / f).string() + "', which dem_predict does not write";
        entries->push_back(fs::path(n) / f);
      }
      if (ec) return "cannot list '" + n + "': " + ec.message();
      dirs.push_back(n);
    } else {
      return "holds '" + n + "', which dem_predict does not write";
    }
  }
  entries->insert(entries->end(), dirs.begin(), dirs.end());
  return "";
}

// --out checked before anything runs: a new folder whose nearest existing
// parent is a writable folder, an empty folder, or a previous result; never
// a link. Throws FileError.
OutDir check_out(const std::string& given) {
  using K = ld::FileError::Kind;
  OutDir o;
  std::error_code ec;
  o.dir = fs::absolute(given, ec).lexically_normal();
  if (!ec && o.dir.filename().empty()) o.dir = o.dir.parent_path();
  if (ec || o.dir == o.dir.root_path())
    throw ld::FileError(K::kUnwritable, "--out '" + given + "': give a folder other than the root");
  const ld::PathKind kind = ld::path_kind(o.dir.string());
  if (kind == ld::PathKind::kSymlink)
    throw ld::FileError(K::kUnwritable, "--out '" + given + "' is a symbolic link; give the folder itself");
  if (kind == ld::PathKind::kRegular || kind == ld::PathKind::kOther)
    throw ld::FileError(K::kUnwritable, "--out '" + given + "' exists and is not a folder");
  if (kind == ld::PathKind::kDirectory) {
    const std::string why = previous_result(o.dir, &o.previous);
    if (!why.empty())
      throw ld::FileError(K::kUnwritable, "--out '" + given + "' " + why +
                                              ": give a new or empty folder, or a previous dem_predict result "
                                              "(which the run replaces as a whole)");
  }
  fs::path up = o.dir.parent_path();
  while (ld::path_kind(up.string()) == ld::PathKind::kMissing && up != up.root_path()) up = up.parent_path();
  if (!fs::is_directory(up, ec) || access(up.c_str(), W_OK | X_OK) != 0)
    throw ld::FileError(K::kUnwritable, "--out '" + given + "': cannot create folders in '" + up.string() + "'");
  return o;
}

// Puts the finished folder `tmp` in the place of o.dir: a rename onto a
// missing or empty folder, else an atomic exchange with the previous result
// (checked again), whose entries are then removed one by one, so nothing
// dem_predict did not write is ever deleted. Throws FileError; o.dir is then
// as it was.
void publish(const fs::path& tmp, const OutDir& o) {
  using K = ld::FileError::Kind;
  std::error_code ec;
  const ld::PathKind kind = ld::path_kind(o.dir.string());
  std::vector<fs::path> old;
  if (kind == ld::PathKind::kDirectory) {
    const std::string why = previous_result(o.dir, &old);
    if (!why.empty()) throw ld::FileError(K::kUnwritable, "--out '" + o.dir.string() + "' changed during the run: " + why);
  } else if (kind != ld::PathKind::kMissing) {
    throw ld::FileError(K::kUnwritable, "--out '" + o.dir.string() + "' changed during the run");
  }
  if (old.empty()) {
    if (::rename(tmp.c_str(), o.dir.c_str()) != 0)
      throw ld::FileError(K::kUnwritable, "cannot rename '" + tmp.string() + "' to '" + o.dir.string() +
                                              "': " + std::strerror(errno));
    return;
  }
  if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, o.dir.c_str(), RENAME_EXCHANGE) != 0) {
    // A file system without the exchange: two renames, with a moment of no DIR.
    const fs::path aside = tmp.string() + "-previous";
    if (::rename(o.dir.c_str(), aside.c_str()) != 0)
      throw ld::FileError(K::kUnwritable, "cannot move the previous result aside: " + std::string(std::strerror(errno)));
    if (::rename(tmp.c_str(), o.dir.c_str()) != 0) {
      const std::string why = std::strerror(errno);
      ::rename(aside.c_str(), o.dir.c_str());
      throw ld::FileError(K::kUnwritable, "cannot rename '" + tmp.string() + "' to '" + o.dir.string() + "': " + why);
    }
    ::rename(aside.c_str(), tmp.c_str());
  }
  // tmp now holds the previous result.
  bool all = true;
  for (const fs::path& e : old) all = fs::remove(tmp / e, ec) && !ec && all;
  all = fs::remove(tmp, ec) && !ec && all;
  if (!all)
    std::cerr << "dem_predict: warning: left the previous result, or what appeared in it, at '" << tmp.string()
              << "'\n";
}

// A new empty folder beside o.dir (same file system, so publish() renames).
fs::path make_temp_beside(const OutDir& o) {
  std::error_code ec;
  fs::create_directories(o.dir.parent_path(), ec);
  if (ec)
    throw ld::FileError(ld::FileError::Kind::kUnwritable,
                        "cannot create '" + o.dir.parent_path().string() + "': " + ec.message());
  std::string tmpl = (o.dir.parent_path() / ("." + o.dir.filename().string() + ".dem_predict-XXXXXX")).string();
  if (!::mkdtemp(tmpl.data()))
    throw ld::FileError(ld::FileError::Kind::kUnwritable,
                        "cannot create a folder beside '" + o.dir.string() + "': " + std::strerror(errno));
  // mkdtemp's 0700, widened to what a plain mkdir gives under the umask.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::chmod(tmpl.c_str(), 0777 & ~mask);
  return tmpl;
}

// Every output can be made beside --out, before anything runs: the
// temporary folder, candidates.csv, summary.json and each candidate's
// folder and forces.csv are created and removed again, with the folders
// made above --out on the way (a name too long for the file system, a
// read-only place: found after the whole batch ran before). Throws FileError.
void probe_outputs(const OutDir& o, const std::vector<ld::CandidateMotion>& cands) {
  fs::path top;  // the topmost missing folder above --out, which make_temp_beside creates
  for (fs::path up = o.dir.parent_path(); up != up.root_path() && ld::path_kind(up.string()) == ld::PathKind::kMissing;
       up = up.parent_path())
    top = up;
  fs::path tmp;
  auto clean = [&] {
    std::error_code ec;
    if (!tmp.empty()) fs::remove_all(tmp, ec);  // the probe's own folder, nothing else
    if (!top.empty()) ld::remove_created_dirs(o.dir.parent_path().string(), top.string());
  };
  try {
    tmp = make_temp_beside(o);
    for (const char* name : {"candidates.csv", "summary.json"}) ld::AtomicFile((tmp / name).string()).discard();
    for (const auto& c : cands) {
      std::error_code ec;
      if (!fs::create_directory(tmp / c.id, ec) || ec)
        throw ld::FileError(ld::FileError::Kind::kUnwritable, "cannot create the folder for candidate '" + c.id +
                                                                  "' beside --out: " + ec.message());
      ld::AtomicFile((tmp / c.id / "forces.csv").string()).discard();
    }
  } catch (const std::exception& e) {
    clean();
    throw ld::FileError(ld::FileError::Kind::kUnwritable, "--out '" + o.dir.string() + "': " + e.what());
  }
  clean();
}

// A candidate whose first waypoint is at t = 0 starts at the fork: it must
// be the bucket's pose there, or the intake refuses it as a jump. "" when
// it is, else what to change (naming the candidate's key and the values).
std::string start_mismatch(const ld::Scene& scene, const ld::Scene& cand, const std::vector<ld::Waypoint>& w,
                           const ld::BucketPose& at, bool from_checkpoint, double tol) {
  if (w.empty() || w[0].t > 1e-9) return "";
  const ld::BucketPose& p = w[0].pose;
  if (std::hypot(p.x - at.x, p.y - at.y) <= tol && std::abs(p.angle - at.angle) <= tol) return "";
  std::ostringstream o;
  o.precision(6);
  const bool scoop = cand.motion == ld::MotionKind::kScoop;
  o << "key '" << (scoop ? "motion.start_gap" : "motion.waypoints") << "': the candidate starts (t = 0) at x = "
    << p.x << " m, y = " << p.y << " m, angle = " << p.angle << " rad, but the bucket is at x = " << at.x
    << " m, y = " << at.y << " m, angle = " << at.angle << " rad ("
    << (from_checkpoint ? "the checkpoint's bucket pose" : "the scene's start, motion.start_gap before the pile")
    << "); every candidate starts where the bucket is: ";
  if (scoop && !from_checkpoint && cand.start_gap != scene.start_gap)
    o << "leave motion.start_gap at the scene's " << scene.start_gap << " m (this candidate has " << cand.start_gap
      << " m), or set it in the scene (--set motion.start_gap=" << cand.start_gap << ")";
  else if (scoop)
    o << "start from a state whose bucket is at the scoop's start, or give the candidate a waypoints plan whose "
         "first waypoint is that pose";
  else
    o << "make motion.waypoints[0] [0, " << at.x << ", " << at.y << ", " << at.angle
      << "], or start it later than t = 0 (the bucket then moves there in a straight line)";
  return o.str();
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
  double threads = 1, extra = 0, max_total = ld::PredictOptions{}.max_total_seconds, share_tol = 0;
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
    } else if (a == "--share-tolerance" && has) {
      if (!parse_number(a, argv[++k], 0, &share_tol)) return 2;
      if (share_tol > ld::kMaxShareTolerance) {
        std::cerr << "dem_predict: --share-tolerance: expected at most " << ld::kMaxShareTolerance << "\n";
        return 2;
      }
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
  OutDir out;
  try {
    out = check_out(out_dir);
    probe_outputs(out, cands);
  } catch (const std::exception& e) {
    std::cerr << "dem_predict: " << e.what() << "\n";
    return 2;
  }

  // The pile is settled even under --from (its model is the checkpoint's).
  const std::string too_long = ld::check_settle_steps(scene);
  if (!too_long.empty()) {
    std::cerr << "dem_predict: " << scene_path << ": " << too_long << "\n";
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
  opt.share_tolerance = share_tol;
  for (std::size_t k = 0; k < cands.size(); ++k) {
    ld::Candidate c;
    c.id = cands[k].id;
    try {
      c.command.waypoints = ld::plan_motion(scene, prepared, cands[k].scene).points();
    } catch (const std::exception& e) {
      std::cerr << "dem_predict: candidates[" << k << "] (id '" << c.id << "'): " << e.what() << "\n";
      return 2;
    }
    const std::string jump = start_mismatch(scene, cands[k].scene, c.command.waypoints, start->state().bucket,
                                            !from.empty(), opt.limits.start_tolerance);
    if (!jump.empty()) {
      std::cerr << "dem_predict: candidates[" << k << "] (id '" << c.id << "'): " << jump << "\n";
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
    // Which candidate to shorten first: the longest plan.
    std::size_t longest = 0;
    for (std::size_t k = 1; k < batch_in.size(); ++k)
      if (batch_in[k].command.waypoints.back().t > batch_in[longest].command.waypoints.back().t) longest = k;
    std::cerr << "dem_predict: " << batch.error << " (--max-total-seconds); the longest is candidates[" << longest
              << "] (id '" << batch_in[longest].id << "'), whose key 'motion' plans "
              << batch_in[longest].command.waypoints.back().t << " s\n";
    return 2;
  }

  bool all_ok = true;
  fs::path tmp;
  try {
    tmp = make_temp_beside(out);
    const double L = prepared.model.bucket.bottom_length();
    const double scale = ld::width_scale(prepared.model);
    std::vector<std::unique_ptr<ld::AtomicFile>> files;
    auto open = [&](const std::string& path) -> std::ostream& {
      files.push_back(std::make_unique<ld::AtomicFile>(path));
      files.back()->out().precision(9);
      return files.back()->out();
    };
    std::ostream& csv = open((tmp / "candidates.csv").string());
    csv << "id,sim_seconds,wall_seconds";
    ld::for_each_metric([&](const ld::MetricField& f) { csv << ',' << f.key; });
    csv << ",guard_ok\n";
    nlohmann::ordered_json rows = nlohmann::ordered_json::array();
    for (std::size_t k = 0; k < batch.candidates.size(); ++k) {
      const ld::CandidateResult& r = batch.candidates[k];
      const ld::ScoopMetrics& m = r.metrics;
      // The motion as commanded (times from the fork), so it can be sent to the live node.
      nlohmann::ordered_json wps = nlohmann::ordered_json::array();
      for (const ld::Waypoint& w : batch_in[k].command.waypoints)
        wps.push_back({number(w.t), number(w.pose.x), number(w.pose.y), number(w.pose.angle)});
      all_ok = all_ok && r.guard_ok && r.error.empty();
      csv << r.id << ',' << r.sim_seconds << ',' << r.wall_seconds;
      ld::for_each_metric([&](const ld::MetricField& f) { csv << ',' << m.*f.value; });
      csv << ',' << (r.guard_ok ? 1 : 0) << '\n';
      fs::create_directory(tmp / r.id);
      std::ostream& f = open((tmp / r.id / "forces.csv").string());
      f << "t,x_over_L,bucket_x,bucket_y,bucket_angle,fx,fy,torque,fx_width,fy_width\n";
      for (const ld::Sample& s : r.samples)
        f << s.time << ',' << s.penetration / L << ',' << s.pose.x << ',' << s.pose.y << ',' << s.pose.angle << ','
          << s.fx << ',' << s.fy << ',' << s.torque << ',' << s.fx * scale << ',' << s.fy * scale << '\n';
      nlohmann::ordered_json row = {{"id", r.id},
                                    {"sim_seconds", number(r.sim_seconds)},
                                    {"wall_seconds", number(r.wall_seconds)}};
      ld::for_each_metric([&](const ld::MetricField& f) { row[f.key] = number(m.*f.value); });
      row["guard_ok"] = r.guard_ok;
      row["guard_message"] = r.guard.message;
      row["error"] = r.error;
      row["waypoints_t_x_y_angle"] = wps;
      rows.push_back(std::move(row));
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
    // What each candidate's metric keys mean, for readers such as plot_candidates.py.
    nlohmann::ordered_json metrics = nlohmann::ordered_json::array();
    ld::for_each_metric([&](const ld::MetricField& f) {
      metrics.push_back({{"key", f.key}, {"name", f.name}, {"unit", f.unit}});
    });
    o["metrics"] = metrics;
    o["candidates"] = rows;
    o["threads"] = batch.threads;
    o["sim_seconds_total"] = number(batch.sim_seconds_total);
    o["wall_seconds"] = number(batch.wall_seconds);
    o["candidate_seconds_per_wall_second"] = number(batch.candidate_seconds_per_wall_second);
    o["cpu_seconds"] = number(batch.cpu_seconds);
    o["share_tolerance"] = opt.share_tolerance;  // > 0: results within it of each plan, not its run alone
    o["steps_total"] = batch.steps_total;
    o["steps_shared"] = batch.steps_shared;
    open((tmp / "summary.json").string()) << o.dump(2, ' ', false, nlohmann::json::error_handler_t::replace)
                                          << "\n";
    for (auto& f : files) f->commit();
    if (plot) {
      const std::string script = plot_script();
      if (script.empty()) {
        std::cerr << "dem_predict: warning: plot_candidates.py not found; no candidates.png\n";
      } else if (std::system(("/usr/bin/python3 " + shell_quote(script) + " " + shell_quote(tmp.string())).c_str()) !=
                 0) {
        std::cerr << "dem_predict: warning: " << script << " failed; no candidates.png\n";
      }
    }
    publish(tmp, out);
  } catch (const std::exception& e) {
    std::error_code ec;
    if (!tmp.empty()) fs::remove_all(tmp, ec);  // the run's own folder, nothing else
    std::cerr << "dem_predict: writing the outputs failed (" << out_dir << " is unchanged): " << e.what() << "\n";
    return 1;
  }
  std::cout << batch.candidates.size() << " candidates, " << batch.sim_seconds_total << " s simulated in "
            << batch.wall_seconds << " s wall on " << batch.threads << " thread(s): "
            << batch.candidate_seconds_per_wall_second << " candidate-seconds per wall second\n"
            << "wrote " << out.dir.string() << "/{candidates.csv,summary.json,<id>/forces.csv}"
            << (out.previous.empty() ? "" : ", replacing the previous result") << "\n";
  for (const auto& r : batch.candidates)
    if (!r.guard_ok) std::cerr << "dem_predict: candidate '" << r.id << "': " << r.guard.message << r.error << "\n";
  return all_ok ? 0 : 1;
}
