// Checkpoints: a State written to a byte stream and read back exactly.
// Loading validates everything (sizes, finite values and their ranges,
// contact indices, the model fingerprint) into a fresh State, so a bad or
// foreign file never touches the state being restored into, and a loaded
// state is one the stepper and the node can use (its time maps onto a ROS
// stamp, its discs lie in the model's domain).
#pragma once

#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <stdexcept>
#include <string>

#include "loader_dem/model.h"
#include "loader_dem/state.h"

namespace loader_dem {

class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Hash of everything in the model that the state's meaning depends on
// (material, dt, walls, bucket shape); a checkpoint only loads into the
// model it was taken with.
uint64_t model_fingerprint(const Model& model);

// Largest sim time a checkpoint may hold [s] (about 31 years): far beyond any
// run, and small enough that every stamp derived from it stays in range.
constexpr double kMaxCheckpointTime = 1e9;
// Largest speed |v| and rim speed |omega| r a disc may have [m/s].
constexpr double kMaxCheckpointSpeed = 1e4;
// Default size limit for load_checkpoint [bytes].
constexpr std::size_t kDefaultMaxCheckpointBytes = std::size_t(1) << 30;

void write_checkpoint(std::ostream& out, const Model& model, const State& state);
// Reads one checkpoint that ends the stream: bytes after it are refused.
State read_checkpoint(std::istream& in, const Model& model);

// Writes through an AtomicFile (safe_file.h): the file at `path` is the old
// one or the whole new one, never a link target or a special file.
void save_checkpoint(const std::string& path, const Model& model, const State& state);
// Reads a regular file of at most max_bytes (read_regular_file: never a link,
// FIFO or device). A file that cannot be read throws FileError; a bad one
// CheckpointError.
State load_checkpoint(const std::string& path, const Model& model,
                      std::size_t max_bytes = kDefaultMaxCheckpointBytes);

}  // namespace loader_dem
