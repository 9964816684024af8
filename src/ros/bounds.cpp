#include "bounds.h"

#include <cmath>
#include <memory>

#include <dirent.h>
#include <sys/stat.h>

#include "conversions.h"

namespace loader_dem {

DirUsage dir_usage(const std::string& dir, const std::string& except) {
  DirUsage u;
  std::unique_ptr<DIR, int (*)(DIR*)> d(::opendir(dir.c_str()), ::closedir);
  if (!d) {
    u.error = "cannot read the folder";
    return u;
  }
  while (const dirent* e = ::readdir(d.get())) {
    const std::string name = e->d_name;
    if (name == "." || name == ".." || name == except) continue;
    struct stat st;
    // lstat: a link is not followed (it is not a file the node wrote).
    if (::lstat((dir + "/" + name).c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    ++u.files;
    u.bytes += uint64_t(st.st_size);
  }
  return u;
}

std::string check_state_budget(const std::string& dir, const std::string& name, uint64_t new_bytes,
                               std::size_t max_files, uint64_t max_bytes) {
  const DirUsage u = dir_usage(dir, name);
  if (!u.error.empty()) return "state_dir: " + u.error;
  if (u.files + 1 > max_files)
    return "state_dir already holds " + std::to_string(u.files) + " other files, and limits/max_saved_states is " +
           std::to_string(max_files) + "; replace an existing checkpoint by its name, or remove some";
  if (new_bytes > max_bytes || u.bytes > max_bytes - new_bytes)
    return "the checkpoint (" + std::to_string(new_bytes) + " bytes) and the other files in state_dir (" +
           std::to_string(u.bytes) + " bytes) would exceed limits/max_state_dir_bytes (" + std::to_string(max_bytes) +
           " bytes); replace an existing checkpoint by its name, or remove some";
  return "";
}

namespace {

// tf2's own frame id: one leading '/' stripped (BufferCore::setTransform).
std::string tf2_frame(const std::string& f) { return !f.empty() && f[0] == '/' ? f.substr(1) : f; }

}  // namespace

TfBounds::TfBounds(std::size_t max_frames, double max_rate)
    : max_frames_(max_frames), min_spacing_ns_(int64_t(std::llround(1e9 / max_rate))) {}

TfBounds::Verdict TfBounds::check(const std::string& parent_in, const std::string& child_in, int64_t stamp_ns,
                                  bool is_static, std::string* why) const {
  const std::string parent = tf2_frame(parent_in), child = tf2_frame(child_in);
  const auto c = newest_.find(child);
  const std::size_t added = (c == newest_.end() ? 1 : 0) + (parent != child && !newest_.count(parent) ? 1 : 0);
  if (frames() + added > max_frames_) {
    *why = "would name a frame beyond the " + std::to_string(max_frames_) +
           " the tf buffer may hold (tf_max_frames); frames held: " + std::to_string(frames());
    return Verdict::kTooManyFrames;
  }
  if (!is_static && c != newest_.end() && c->second != kNone && stamp_ns - c->second < min_spacing_ns_) {
    // Also a stamp older than the newest: a frame's samples come in order.
    *why = "stamped less than 1 / tf_max_rate after the frame's newest sample (" +
           conv::num(double(stamp_ns - c->second) * 1e-9) + " s)";
    return Verdict::kTooFast;
  }
  return Verdict::kAdmit;
}

void TfBounds::note(const std::string& parent_in, const std::string& child_in, int64_t stamp_ns, bool is_static,
                    bool stored) {
  const std::string parent = tf2_frame(parent_in), child = tf2_frame(child_in);
  newest_.emplace(parent, kNone);
  auto& newest = newest_.emplace(child, kNone).first->second;
  if (stored && !is_static && (newest == kNone || stamp_ns > newest)) newest = stamp_ns;
}

void TfBounds::clear_samples() {
  for (auto& f : newest_) f.second = kNone;
}

}  // namespace loader_dem
