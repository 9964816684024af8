// Bounds on what a client can make the node keep: checkpoints on disk
// (~save_state) and frames and samples in the tf buffer (/tf, /tf_static).
// ROS-free; unit-tested in test/ros/test_bounds.cpp, the node's use in
// test/ros/test_bounds.py.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

namespace loader_dem {

// Regular files directly inside a folder and their bytes (links, folders
// and special files are not counted: the node never writes them).
struct DirUsage {
  std::size_t files = 0;
  uint64_t bytes = 0;  // [bytes] st_size summed
  std::string error;   // non-empty when the folder could not be read
};
// The usage of `dir`, leaving out the entry named `except` (the checkpoint
// about to be replaced, which must not count twice).
DirUsage dir_usage(const std::string& dir, const std::string& except);

// "" when writing a checkpoint of `new_bytes` as `name` into `dir` keeps the
// folder within `max_files` regular files and `max_bytes` bytes (a file
// already named `name` is replaced, so it counts once, at its new size);
// else why not, naming the parameter.
std::string check_state_budget(const std::string& dir, const std::string& name, uint64_t new_bytes,
                               std::size_t max_files, uint64_t max_bytes);

// Admission of transforms into a tf2 buffer. tf2 keeps every frame name it
// has seen for good (clear() empties the samples, not the names), and a
// frame's cache holds every sample within the cache time of its newest,
// however close together their stamps: a publisher can grow the buffer by
// new frame names, or by samples nanoseconds apart. Here a transform that
// would name more than max_frames frames is refused, and a non-static
// sample of a frame must be at least 1 / max_rate newer than that frame's
// newest one, so a frame holds at most cache_time * max_rate + 1 samples.
class TfBounds {
 public:
  enum class Verdict { kAdmit, kTooManyFrames, kTooFast };

  TfBounds() = default;
  TfBounds(std::size_t max_frames, double max_rate);

  // Whether parent -> child stamped `stamp_ns` [ns] may enter; *why says
  // why not. Frame ids as tf2 keeps them (one leading '/' stripped).
  Verdict check(const std::string& parent, const std::string& child, int64_t stamp_ns, bool is_static,
                std::string* why) const;
  // Handed to tf2: both frame names are in its buffer now, and, when tf2
  // took the sample (`stored`, non-static), `stamp_ns` is the child's newest.
  void note(const std::string& parent, const std::string& child, int64_t stamp_ns, bool is_static, bool stored);
  // The tf buffer was cleared: its samples are gone, its frame names stay.
  void clear_samples();

  std::size_t frames() const { return newest_.size(); }
  std::size_t max_frames() const { return max_frames_; }

 private:
  static constexpr int64_t kNone = INT64_MIN;
  std::size_t max_frames_ = 1000;
  int64_t min_spacing_ns_ = 1000000;  // 1 / max_rate [ns]
  std::map<std::string, int64_t> newest_;  // frame -> newest non-static stamp [ns], or kNone
};

}  // namespace loader_dem
