// bag_predict IN.bag OUT.bag [options]
// Replays the bucket motion recorded in a bag through the DEM, offline (no
// ROS master), as fast as the CPU allows, and writes the forces the live
// node would have published: ResistiveForce and WrenchStamped, stamped with
// the ROS time each sample belongs to (and recorded at that time).
//
// The motion comes from BucketTrajectory messages (default) or from tf
// (pile -> bucket, /tf and /tf_static, composed through any chain). Sim
// time 0 is the bag's first message; each trajectory is applied when the
// bag received it, exactly as the live node applies one, with the same
// validation (config/node.yaml limits).
//
// The bag is hostile input. Its structure is checked against the file size,
// and rosbag reads it in a child process that sends the extracted messages
// back over a pipe, so a crash or a hang inside rosbag becomes "corrupted
// bag" instead of taking bag_predict down. All ROS time arithmetic is done in
// 64-bit nanoseconds, the simulated span is bounded (--max-duration), and the
// output is written to a temporary next to OUT that replaces OUT only when
// the whole run succeeded. Exit status: 0 ok, 2 bad input, 1 failure.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <map>
#include <memory>
#include <new>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <geometry_msgs/WrenchStamped.h>
#include <rosbag/bag.h>
#include <tf2/buffer_core.h>
#include <tf2_msgs/TFMessage.h>

#include "bag_reader.h"
#include "conversions.h"
#include "loader_dem/safe_file.h"
#include "loader_dem/scene_file.h"
#include "names.h"
#include "params.h"
#include "intake.h"
#include "tf_follow.h"

namespace {

using namespace loader_dem;

constexpr double kDefaultMaxDuration = 3600.0;  // [s]
constexpr double kMaxMaxDuration = 1e8;         // keeps every sum of times far inside ros::Time [s]
constexpr double kDefaultReadTimeout = 60.0;    // [s]
using bag::BadInput;
using bag::BagContents;
using conv::num;

std::string stamp_text(const ros::Time& t) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", double(t.sec) + 1e-9 * double(t.nsec));
  return b;
}

void usage() {
  std::cerr
      << "usage: bag_predict IN.bag OUT.bag [options]\n"
         "  --scene PATH         scene YAML (default: the package's config/paper.yaml)\n"
         "  --set key=value      scene override, repeatable (keys: config/paper.yaml)\n"
         "  --source trajectory|tf   motion from BucketTrajectory messages (default) or tf\n"
         "  --topic NAME         only this BucketTrajectory topic (default: any)\n"
         "  --rate HZ            force samples per simulated second (default 100)\n"
         "  --filter-cutoff HZ   low-pass cutoff of the filtered force (default 10)\n"
         "  --pile-frame NAME    (default pile)   --bucket-frame NAME (default bucket)\n"
         "  --extra SECONDS      keep simulating after the bag ends (default 0)\n"
         "  --max-speed M/S  --max-angular-rate RAD/S   command limits (defaults as config/node.yaml)\n"
         "  --max-duration SECONDS   longest simulated span accepted (default 3600, at most 1e8):\n"
         "                       a bag, --extra or a trajectory (receive time, or stamp plus its\n"
         "                       last waypoint) reaching past it is refused before any stepping;\n"
         "                       tf stamps further than this outside the bag's span are ignored\n"
         "  --read-timeout SECONDS   longest time reading the bag may take (default 60)\n"
         "OUT is written to a temporary next to it and replaces OUT only when the run succeeds;\n"
         "OUT may not be IN (nor a link to it), a directory, a symbolic link or a special file.\n"
         "Exit status: 0 ok; 2 bad input (options, a corrupted or unreadable bag, no usable\n"
         "motion in it, a span past --max-duration, a bad OUT); 1 failure (the guard stopped\n"
         "the simulation, writing OUT failed).\n";
}

struct Options {
  std::string in, out, scene, topic;
  std::vector<std::string> sets;
  bool tf = false;
  double rate = 100, cutoff = 10, extra = 0;
  double max_duration = kDefaultMaxDuration, read_timeout = kDefaultReadTimeout;
  std::string pile = names::kDefaultPileFrame, bucket = names::kDefaultBucketFrame;
  CommandLimits limits;
};

bool parse(int argc, char** argv, Options* o) {
  std::vector<std::string> pos;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    auto next = [&](std::string* v) {
      if (k + 1 >= argc) return false;
      *v = argv[++k];
      return true;
    };
    auto number = [&](double* v) {
      std::string s;
      if (!next(&s)) return false;
      char* end = nullptr;
      *v = std::strtod(s.c_str(), &end);
      return !s.empty() && end && *end == '\0' && std::isfinite(*v);
    };
    std::string s;
    bool ok = true;
    if (a == "-h" || a == "--help") { usage(); std::exit(0); }
    else if (a == "--scene") ok = next(&o->scene);
    else if (a == "--set") { ok = next(&s); o->sets.push_back(s); }
    else if (a == "--topic") ok = next(&o->topic);
    else if (a == "--source") {
      ok = next(&s) && (s == "trajectory" || s == "tf");
      o->tf = s == "tf";
    }
    else if (a == "--rate") ok = number(&o->rate) && o->rate > 0;
    else if (a == "--filter-cutoff") ok = number(&o->cutoff) && o->cutoff >= 0;
    else if (a == "--extra") ok = number(&o->extra) && o->extra >= 0 && o->extra <= kMaxMaxDuration;
    else if (a == "--pile-frame") ok = next(&o->pile);
    else if (a == "--bucket-frame") ok = next(&o->bucket);
    else if (a == "--max-speed") ok = number(&o->limits.max_speed) && o->limits.max_speed > 0;
    else if (a == "--max-angular-rate") ok = number(&o->limits.max_angular_rate) && o->limits.max_angular_rate > 0;
    else if (a == "--max-duration")
      ok = number(&o->max_duration) && o->max_duration > 0 && o->max_duration <= kMaxMaxDuration;
    else if (a == "--read-timeout") ok = number(&o->read_timeout) && o->read_timeout > 0 && o->read_timeout <= 1e6;
    else if (!a.empty() && a[0] != '-') pos.push_back(a);
    else ok = false;
    if (!ok) {
      std::cerr << "bag_predict: bad or incomplete argument '" << a << "'\n";
      return false;
    }
  }
  if (pos.size() != 2) {
    std::cerr << "bag_predict: expected IN.bag and OUT.bag, got " << pos.size() << " file arguments\n";
    return false;
  }
  // The live node's rule (params.cpp): a frame equal to the other is an
  // identity tf, which would hold the bucket at the pile's origin.
  if (o->pile.empty() || o->bucket.empty() || o->pile == o->bucket) {
    std::cerr << "bag_predict: --pile-frame '" << o->pile << "' and --bucket-frame '" << o->bucket
              << "' must be two different, non-empty frame names\n";
    return false;
  }
  o->in = pos[0];
  o->out = pos[1];
  if (o->scene.empty()) o->scene = default_scene_path();
  return !o->scene.empty();
}

// Closes a bag being written on every path; a close that throws while an
// error is already on its way must not end the process.
struct BagCloser {
  rosbag::Bag* bag;
  ~BagCloser() {
    try {
      bag->close();
    } catch (...) {
    }
  }
};

int run(int argc, char** argv) {
  Options opt;
  if (!parse(argc, argv, &opt)) {
    usage();
    return 2;
  }
  remove_temporaries_on_signals();
  ros::Time::init();  // offline: ros::Time arithmetic only, no master

  // Input: a regular file (a symlink to one is fine), never a FIFO or device.
  const int in_fd = ::open(opt.in.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (in_fd < 0) {
    const int e = errno;
    throw BadInput("cannot open " + opt.in + ": " + (e == ENOENT ? std::string("no such file") : std::strerror(e)));
  }
  struct stat in_st {};
  if (::fstat(in_fd, &in_st) != 0) throw BadInput("cannot stat " + opt.in + ": " + std::strerror(errno));
  if (!S_ISREG(in_st.st_mode))
    throw BadInput(opt.in + " is not a regular file (" +
                   (S_ISDIR(in_st.st_mode) ? "a directory" : S_ISFIFO(in_st.st_mode) ? "a FIFO" : "a device or socket") + ")");

  // Output: checked now so a bad OUT fails before the work; AtomicFile checks again.
  switch (path_kind(opt.out)) {
    case PathKind::kDirectory: throw BadInput("OUT " + opt.out + " is a directory");
    case PathKind::kSymlink: throw BadInput("OUT " + opt.out + " is a symbolic link; not replaced");
    case PathKind::kOther: throw BadInput("OUT " + opt.out + " is not a regular file (a device, FIFO or socket); not replaced");
    default: break;
  }
  struct stat out_st {};
  if (same_file(opt.in, opt.out) ||
      (::stat(opt.out.c_str(), &out_st) == 0 && out_st.st_dev == in_st.st_dev && out_st.st_ino == in_st.st_ino))
    throw BadInput("OUT " + opt.out + " is the input bag " + opt.in + " (the same file); refusing to overwrite it");

  BagContents bag = bag::read_bag(in_fd, uint64_t(in_st.st_size), bag::ReadOptions{opt.in, opt.tf, opt.topic, opt.read_timeout});
  ::close(in_fd);
  if (bag.messages == 0) throw BadInput(opt.in + " holds no messages");

  // Bound the simulated span before anything is stepped.
  const ros::Time epoch = bag.begin;  // sim time 0
  const double span = conv::seconds_between(bag.begin, bag.end);
  if (!(span + opt.extra <= opt.max_duration))
    throw BadInput(opt.in + " spans " + num(span) + " s (" + stamp_text(bag.begin) + " to " + stamp_text(bag.end) +
                   ")" + (opt.extra > 0 ? " plus --extra " + num(opt.extra) + " s" : "") +
                   ", more than --max-duration " + num(opt.max_duration) + " s");
  ros::Time last_stamp;
  if (!conv::checked_stamp(epoch, opt.max_duration, &last_stamp))
    throw BadInput(opt.in + " starts at " + stamp_text(epoch) + ", less than --max-duration " + num(opt.max_duration) +
                   " s before the end of ROS time");

  const double tf_cache = span + 2 * opt.max_duration + 2;  // the whole bag and its tf window [s]
  if (opt.tf && double(bag.end.sec) + opt.max_duration + tf_cache > 4294967295.0)
    throw BadInput(opt.in + " ends at " + stamp_text(bag.end) + ", too close to the end of ROS time for tf");
  tf2::BufferCore tf_buffer{ros::Duration(tf_cache)};
  std::size_t tf_ignored = 0;
  std::string tf_why;
  if (!opt.tf) {
    if (bag.commands.empty()) throw BadInput(opt.in + ": " + bag::no_commands_reason(bag, opt.topic));
    for (std::size_t k = 0; k < bag.commands.size(); ++k) {
      const auto& c = bag.commands[k];
      const double received = conv::seconds_between(epoch, c.first);
      double last = 0;  // the latest waypoint time
      for (const auto& w : c.second.waypoints) last = std::max(last, w.time_from_start.toSec());
      const bool now = c.second.header.stamp.isZero();
      const double start = now ? received : conv::seconds_between(epoch, c.second.header.stamp);
      if (!(start + last + opt.extra <= opt.max_duration))
        throw BadInput(opt.in + ": trajectory " + std::to_string(k) + " (received at " + num(received) + " s" +
                       (now ? "" : ", stamped " + num(start) + " s") + " after the bag's start) ends at " +
                       num(start + last) + " s" + (opt.extra > 0 ? " plus --extra " + num(opt.extra) + " s" : "") +
                       ", past --max-duration " + num(opt.max_duration) + " s");
    }
  } else {
    // tf2 adds its cache time to stamps and subtracts stamps in 32-bit
    // ros::Time / ros::Duration, which throws out of range: keep only stamps
    // within --max-duration of the bag's span.
    const int64_t lo = int64_t(bag.begin.sec) - int64_t(opt.max_duration) - 1;
    const int64_t hi = int64_t(bag.end.sec) + int64_t(opt.max_duration) + 1;
    for (auto& st : bag.transforms) {
      auto& t = st.second;
      const auto& q = t.transform.rotation;
      const auto& p = t.transform.translation;
      const double qn = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
      std::string why;
      if (t.header.stamp.nsec >= 1000000000u)
        why = "stamp with nsec >= 1e9";
      else if (!st.first && (int64_t(t.header.stamp.sec) < lo || int64_t(t.header.stamp.sec) > hi))
        why = "stamp " + stamp_text(t.header.stamp) + " is more than --max-duration outside the bag's span";
      else if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || !std::isfinite(qn))
        why = "non-finite transform";
      else if (std::abs(qn - 1.0) > 0.01)
        why = "rotation is not a unit quaternion";
      else if (t.header.frame_id.empty() || t.child_frame_id.empty() || t.header.frame_id == t.child_frame_id)
        why = "empty or equal frame ids";
      else if (!tf_buffer.setTransform(t, "bag", st.first))
        why = "refused by tf2";
      if (!why.empty()) {
        ++tf_ignored;
        tf_why = t.header.frame_id + " -> " + t.child_frame_id + ": " + why;
      }
    }
    if (tf_ignored > 0)
      std::cerr << "bag_predict: warning: ignored " << tf_ignored << " of " << bag.transforms.size()
                << " transforms (the last: " << tf_why << ")\n";
    std::string err;
    if (!tf_buffer.canTransform(opt.pile, opt.bucket, ros::Time(0), &err)) {
      std::vector<std::string> frames;
      tf_buffer._getFrameStrings(frames);
      std::string list;
      for (std::size_t k = 0; k < frames.size() && k < 10; ++k) list += (k ? ", " : "") + frames[k];
      if (frames.size() > 10) list += ", ...";
      throw BadInput(opt.in + ": no " + opt.pile + " -> " + opt.bucket + " transform in the bag's tf (" +
                     std::to_string(bag.transforms.size()) + " transforms; frames: " + (list.empty() ? "none" : list) +
                     ")");
    }
  }

  Session session;
  try {
    session = build_session(opt.scene, opt.sets, opt.rate, "--rate", opt.cutoff).session;
  } catch (const std::exception& e) {
    throw BadInput(e.what());
  }

  const double dt = session.model().dt;
  double t_end = span + opt.extra;
  TfFollower follower(opt.pile, opt.bucket, 200.0, 0.0, opt.limits);
  follower.restart(0.0, session.state().bucket);

  std::unique_ptr<AtomicFile> out_file;
  try {
    out_file = std::make_unique<AtomicFile>(opt.out);
  } catch (const FileError& e) {
    throw BadInput(std::string("cannot write OUT: ") + e.what());
  }
  // rosbag opens by path and follows links: hand it our own descriptor of
  // the temporary, opened without following links.
  const int tmp_fd = ::open(out_file->temp_path().c_str(), O_RDWR | O_NOFOLLOW | O_CLOEXEC);
  struct stat tmp_st {};
  if (tmp_fd < 0 || ::fstat(tmp_fd, &tmp_st) != 0 || !S_ISREG(tmp_st.st_mode) || tmp_st.st_size != 0)
    throw std::runtime_error("cannot open the temporary " + out_file->temp_path());
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } tmp_closer{tmp_fd};
  const std::string tmp_fd_path = "/proc/self/fd/" + std::to_string(tmp_fd);
  rosbag::Bag out;
  BagCloser closer{&out};
  out.open(::access(tmp_fd_path.c_str(), W_OK) == 0 ? tmp_fd_path : out_file->temp_path(), rosbag::bagmode::Write);

  conv::ForceContext ctx;
  ctx.epoch = epoch;
  ctx.pile_frame = opt.pile;
  ctx.width_scale = session.width_scale();
  ctx.filter_cutoff = opt.cutoff;
  std::size_t accepted = 0, rejected = 0, written = 0;
  std::vector<Sample> samples;
  const auto w0 = std::chrono::steady_clock::now();
  auto run_to = [&](double t) {
    while (session.time() + 0.5 * dt < t && !session.diverged()) {
      double chunk = t;
      if (opt.tf) {
        // tf is known for the whole bag: extend the plan one chunk ahead.
        const double t_chunk = std::min(t, session.time() + 0.05);
        Trajectory plan;
        if (follower.extend(tf_buffer, epoch, session.time(), t_chunk, ros::TIME_MAX, &plan)) session.set_plan(plan);
        chunk = std::min(t, follower.known_until());
        if (chunk <= session.time() + 0.5 * dt) chunk = t;  // past the last sample: hold
      }
      samples.clear();
      session.advance(chunk, 0.0, &samples);
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
      ctx.real_time_factor = wall > 0 ? session.time() / wall : 0.0;
      for (const Sample& s : samples) {
        ros::Time stamp;
        if (!s.finite() || !conv::checked_stamp(epoch, s.time, &stamp)) continue;
        const conv::SampleMessages m = conv::sample_messages(s, stamp, ctx, opt.bucket);
        out.write(names::kBagForceTopic, stamp, m.force);
        out.write(names::kBagWrenchTopic, stamp, m.wrench);
        ++written;
      }
    }
  };

  for (const auto& c : bag.commands) {
    const double received = conv::seconds_between(epoch, c.first);
    run_to(received);
    const std::string why = take_command(c.second, epoch, opt.pile, opt.limits, &session);
    if (why.empty()) {
      // Bounded by the check above; min() keeps it so whatever merge does.
      t_end = std::min(std::max(t_end, session.plan().end_time() + opt.extra), opt.max_duration);
      ++accepted;
    } else {
      ++rejected;
      std::cerr << "bag_predict: rejected the trajectory received at " << num(received) << " s: " << why << "\n";
    }
  }
  run_to(t_end);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  if (session.diverged()) {
    std::cerr << "bag_predict: the guard stopped the simulation: " << session.guard_status().message
              << "; " << opt.out << " not written\n";
    return 1;
  }
  if (!opt.tf && accepted == 0)
    throw BadInput(opt.in + ": none of its " + std::to_string(bag.commands.size()) +
                   " trajectories was accepted; " + opt.out + " not written");
  out.close();
  try {
    out_file->commit();
  } catch (const FileError& e) {
    std::cerr << "bag_predict: " << e.what() << "\n";
    return 1;
  }
  std::cout << "bag_predict: " << (opt.tf ? "tf" : std::to_string(bag.commands.size()) + " trajectories")
            << " (" << accepted << " accepted, " << rejected << " rejected), " << num(session.time())
            << " s simulated in " << num(wall) << " s (" << num(wall > 0 ? session.time() / wall : 0)
            << "x real time), " << written << " ResistiveForce + " << written << " WrenchStamped -> "
            << opt.out << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const BadInput& e) {
    std::cerr << "bag_predict: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "bag_predict: failed: " << e.what() << "\n";
    return 1;
  } catch (...) {
    std::cerr << "bag_predict: failed with an unknown error\n";
    return 1;
  }
}
