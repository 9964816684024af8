// Scene files: YAML in, Scene out. Every key is declared once in the schema
// (key, type, range, unit, default, meaning); config/paper.yaml documents the
// same keys, and the CLI and the ROS node both load through here.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "loader_dem/scene.h"

namespace loader_dem {

// A bad or missing scene key. what() names the key and what was expected.
class SceneError : public std::runtime_error {
 public:
  SceneError(const std::string& key, const std::string& msg)
      : std::runtime_error("scene key '" + key + "': " + msg), key_(key) {}
  const std::string& key() const { return key_; }

 private:
  std::string key_;
};

// kNumberOrAuto: a number, or "auto" (the fallback) for a value derived from
// the rest of the scene.
enum class KeyType { kNumber, kInteger, kBool, kChoice, kList, kNumberOrAuto };

struct SchemaKey {
  const char* key;      // dotted path, e.g. "material.k_n"
  KeyType type;
  const char* fallback; // default, as YAML text
  double min, max;      // inclusive range for numbers
  const char* choices;  // "a|b" for kChoice
  const char* unit;
  const char* meaning;
};

// Every key a scene may hold.
const std::vector<SchemaKey>& scene_schema();

// Largest scene file read [bytes]: room for particles.list's 2e6 discs (the
// bound of pile.count, and of the list) at about 60 characters a disc.
constexpr std::size_t kMaxSceneBytes = std::size_t(128) << 20;

// The bytes of a scene file: a regular file (no symlink, directory, FIFO or
// device) of at most kMaxSceneBytes. Throws FileError (safe_file.h).
std::string read_scene_file(const std::string& path);

// Loads a scene file, applying "key=value" overrides (value is YAML) on top.
// The root must be a mapping; a key given twice in one mapping is an error.
// Throws SceneError for a bad key or value, FileError (a std::runtime_error)
// if the file cannot be read.
Scene load_scene_file(const std::string& path, const std::vector<std::string>& overrides = {});
// Same, from YAML text (used by tests and the node's parameter string).
Scene load_scene_text(const std::string& yaml, const std::vector<std::string>& overrides = {});

// Most DEM steps settling a scene's pile may take in the faces without a
// step budget of their own (the node's startup and ~reset, bag_predict,
// dem_predict): dem_run's --max-steps default [-].
constexpr double kMaxSettleSteps = 1e8;
// Most disc-steps (discs x steps) settling may take in those faces: the
// paper's pile (374 discs, 3e5 steps) takes about 1e8; 1e10 still allows
// some 3e4 discs at the paper's dt [-].
constexpr double kMaxSettleDiscSteps = 1e10;

// Empty when settling `scene`'s pile takes at most kMaxSettleSteps steps
// (pile.settle_time / time.dt) and at most kMaxSettleDiscSteps disc-steps
// (pile.count times that), else why, naming the keys.
std::string check_settle_steps(const Scene& scene);

}  // namespace loader_dem
