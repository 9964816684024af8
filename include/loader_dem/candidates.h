// Candidates files (dem_predict --candidates): a YAML list of candidate
// bucket motions for predict_batch (predict.h), each
//   - id: deep_60            # a plain file name (safe_file.h), unique, UTF-8,
//                            # without ',' or '"' (a field of candidates.csv)
//     motion: {plan: scoop, depth: 0.12, lift_angle_deg: 60}
// where `motion` is a block of the scene schema's motion.* keys
// (config/paper.yaml); the keys a candidate leaves out take the scene's
// values. Each candidate is checked by the scene loader, so a value is
// refused exactly as it would be in a scene file.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "loader_dem/scene.h"

namespace loader_dem {

// A bad candidates file. what() names the entry (index and id when known)
// and the key.
class CandidatesError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct CandidateMotion {
  std::string id;
  // The scene with the candidate's motion block applied, less its
  // particles.list (the batch runs on the base scene's discs).
  Scene scene;
};

constexpr std::size_t kMaxCandidates = 1024;                        // entries in one file [-]
constexpr std::size_t kMaxCandidatesBytes = std::size_t(16) << 20;  // size of the file [bytes]

// Parses a candidates file's text against the scene (its YAML text and the
// key=value overrides applied to it). Throws CandidatesError.
std::vector<CandidateMotion> load_candidates_text(const std::string& candidates_yaml,
                                                  const std::string& scene_yaml,
                                                  const std::vector<std::string>& overrides = {});
// Same, from a regular file of at most kMaxCandidatesBytes (FileError when
// it cannot be read).
std::vector<CandidateMotion> load_candidates_file(const std::string& path, const std::string& scene_yaml,
                                                  const std::vector<std::string>& overrides = {});

}  // namespace loader_dem
