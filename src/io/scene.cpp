// YAML scene loading. All checking happens here, before anything is built:
// a bad scene is rejected whole with the key that is wrong.
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include <nlohmann/json.hpp>

#include "loader_dem/candidates.h"
#include "loader_dem/safe_file.h"
#include "loader_dem/scene_file.h"
#include "scene_checks.h"

namespace loader_dem {

namespace {

const SchemaKey* find_key(const std::string& key) {
  for (const auto& k : scene_schema())
    if (key == k.key) return &k;
  return nullptr;
}

bool is_section(const std::string& prefix) {
  for (const auto& k : scene_schema())
    if (std::string(k.key).rfind(prefix + ".", 0) == 0) return true;
  return false;
}

// Keys that scenes once set and may no longer, with the reason and what to
// do; a scene that still sets one gets this message, not "unknown key".
struct RemovedKey {
  const char* key;
  const char* why;
};
constexpr RemovedKey kRemovedKeys[] = {
    {"numerics.contact_precision",
     "was removed: the float path was slower and no more accurate (bench/results/results.md); remove the key"},
};

const RemovedKey* find_removed(const std::string& key) {
  for (const auto& k : kRemovedKeys)
    if (key == k.key) return &k;
  return nullptr;
}

bool is_removed_section(const std::string& prefix) {
  for (const auto& k : kRemovedKeys)
    if (std::string(k.key).rfind(prefix + ".", 0) == 0) return true;
  return false;
}

std::string text_of(const YAML::Node& n) {
  if (n.IsScalar()) return n.Scalar();
  YAML::Emitter e;
  e << YAML::Flow << n;
  std::string s = e.c_str();
  return s.size() > 60 ? s.substr(0, 57) + "..." : s;
}

// A YAML scalar as a number, as yaml-cpp's as<double>() reads it (no
// leading blanks, trailing blanks allowed, no hex); false if it is none.
bool parse_double(const std::string& s, double* out) {
  if (s.empty() || std::isspace((unsigned char)s[0]) || s.find_first_of("xX") != std::string::npos) return false;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str()) return false;
  while (*end && std::isspace((unsigned char)*end)) ++end;
  if (*end) return false;
  *out = v;
  return true;
}

// Builds a YAML::Node tree from parser events. Unlike YAML::Load it rejects
// a key given twice in one mapping (yaml-cpp keeps both and the first wins,
// PyYAML and rosparam take the last: either way one is silently dropped),
// and it reads `particles.list` rows straight into numbers: a tree node
// costs hundreds of bytes, and a list of a million discs would not fit.
class TreeBuilder : public YAML::EventHandler {
 public:
  // fast_list: collect particles.list rows into list() instead of the tree.
  // base: the key this text is the value of (for an override), "" for a file.
  TreeBuilder(bool fast_list, std::string base) : fast_list_(fast_list), base_(std::move(base)) {}

  YAML::Node root() const { return root_; }
  bool has_list() const { return list_found_; }
  std::vector<std::array<double, 6>>& list() { return list_; }
  // The first bad row of the fast list, thrown only if the list is read.
  const std::string& list_error_key() const { return list_error_key_; }
  const std::string& list_error() const { return list_error_; }

  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t anchor) override {
    if (in_list_) return list_value(nullptr);
    add(YAML::Node(YAML::NodeType::Null), anchor, "null");
  }
  void OnAlias(const YAML::Mark&, YAML::anchor_t anchor) override {
    if (in_list_) return list_value(nullptr);
    const auto it = anchors_.find(anchor);
    if (it == anchors_.end()) throw SceneError(where(), "alias to an unknown anchor");
    add(it->second, 0, it->second.IsScalar() ? it->second.Scalar() : std::string());
  }
  void OnScalar(const YAML::Mark&, const std::string& tag, YAML::anchor_t anchor,
                const std::string& value) override {
    if (in_list_) return list_value(&value);
    YAML::Node n(value);
    if (!tag.empty()) n.SetTag(tag);
    add(n, anchor, value);
  }
  void OnSequenceStart(const YAML::Mark&, const std::string& tag, YAML::anchor_t anchor,
                       YAML::EmitterStyle::value) override {
    if (in_list_) return list_open();
    if (fast_list_ && anchor == 0 && at_particles_list()) {
      key_check();
      in_list_ = true;
      list_found_ = true;
      list_depth_ = 1;
      list_.clear();
      return;
    }
    open(YAML::NodeType::Sequence, tag, anchor);
  }
  void OnSequenceEnd() override {
    if (in_list_) return list_close();
    close();
  }
  void OnMapStart(const YAML::Mark&, const std::string& tag, YAML::anchor_t anchor,
                  YAML::EmitterStyle::value) override {
    if (in_list_) {
      list_open();
      row_nested_ = true;  // a mapping is never a row, nor a number in one
      return;
    }
    open(YAML::NodeType::Map, tag, anchor);
  }
  void OnMapEnd() override {
    if (in_list_) return list_close();
    close();
  }

 private:
  struct Frame {
    YAML::Node node;
    bool is_map = false;
    bool have_key = false;       // a key was read, its value is next
    std::string key;             // that key
    std::string path;            // dotted path of this collection ("" at the root)
    std::size_t index = 0;       // next sequence index
    std::unordered_set<std::string> keys;
    YAML::anchor_t anchor = 0;
  };

  // The value about to be read is the root's particles: list.
  bool at_particles_list() const {
    if (base_ == "particles.list") return stack_.empty();  // an override's value
    return base_.empty() && stack_.size() == 2 && stack_[0].is_map && stack_[0].have_key &&
           stack_[0].key == "particles" && stack_[1].is_map && stack_[1].have_key && stack_[1].key == "list";
  }
  // Path of the value about to be read.
  std::string value_path() const {
    if (stack_.empty()) return base_;
    const Frame& f = stack_.back();
    if (f.is_map) return f.have_key ? (f.path.empty() ? f.key : f.path + "." + f.key) : f.path;
    return f.path + "[" + std::to_string(f.index) + "]";
  }
  std::string where() const {
    const std::string p = value_path();
    return p.empty() ? "<root>" : p;
  }
  // A collection may not be a key: scene keys are names.
  void key_check() const {
    if (!stack_.empty() && stack_.back().is_map && !stack_.back().have_key)
      throw SceneError(stack_.back().path.empty() ? "<root>" : stack_.back().path,
                       "a key must be a plain name, got a list or mapping");
  }
  void open(YAML::NodeType::value type, const std::string& tag, YAML::anchor_t anchor) {
    key_check();
    count_node();
    Frame f;
    f.node = YAML::Node(type);
    if (!tag.empty()) f.node.SetTag(tag);
    f.is_map = type == YAML::NodeType::Map;
    f.path = value_path();
    f.anchor = anchor;
    if (anchor) anchors_[anchor] = f.node;
    stack_.push_back(std::move(f));
  }
  void close() {
    Frame f = std::move(stack_.back());
    stack_.pop_back();
    if (f.is_map && f.have_key) throw SceneError(where(), "mapping ends after a key");
    add(f.node, 0, "");
  }
  // A finished node: the root, a sequence item, a key or a key's value.
  void add(const YAML::Node& n, YAML::anchor_t anchor, const std::string& scalar) {
    if (n.IsScalar() || n.IsNull()) count_node();
    if (anchor) anchors_[anchor] = n;
    if (stack_.empty()) {
      root_ = n;
      return;
    }
    Frame& f = stack_.back();
    if (!f.is_map) {
      f.node.push_back(n);
      ++f.index;
      return;
    }
    if (!f.have_key) {
      if (!n.IsScalar())
        throw SceneError(f.path.empty() ? "<root>" : f.path, "a key must be a plain name, got '" +
                                                                  (n.IsNull() ? std::string("null") : scalar) + "'");
      if (!f.keys.insert(scalar).second)
        throw SceneError(f.path.empty() ? scalar : f.path + "." + scalar,
                         "duplicate key (given twice in one mapping)");
      f.key = scalar;
      f.have_key = true;
      return;
    }
    f.node.force_insert(f.key, n);
    f.have_key = false;
  }

  // A tree node costs hundreds of bytes: a scene is small, except for
  // particles.list, which does not go into the tree.
  void count_node() {
    if (++nodes_ > kMaxTreeNodes)
      throw SceneError(where(), "more than " + std::to_string(kMaxTreeNodes) +
                                    " YAML values outside particles.list; a scene is not that large");
  }

  // --- particles.list rows, straight to numbers
  void list_bad(const std::string& msg) {
    if (list_error_.empty()) {
      list_error_key_ = "particles.list[" + std::to_string(list_.size()) + "]";
      list_error_ = msg;
    }
    row_bad_ = true;
  }
  void list_value(const std::string* value) {
    if (list_depth_ == 1) {  // an item that is not a row
      list_bad(std::string("expected ") + kRowWhat + ", got '" + (value ? *value : std::string("null")) + "'");
      push_row({});  // keeps the index of later rows right
      return;
    }
    if (list_depth_ > 2) return;  // inside a nested collection: already bad
    if (row_n_ < int(row_vals_.size())) {
      if (value) row_vals_[row_n_] = *value;  // reuses the string's capacity: no allocation per number
      else row_vals_[row_n_] = "null";
    }
    double v = NAN;
    if (!(value && parse_double(*value, &v))) row_nonnumber_ = true;
    if (row_n_ < 6) row_[row_n_] = v;
    ++row_n_;
  }
  void list_open() {
    ++list_depth_;
    if (list_depth_ == 2) {
      row_n_ = 0;
      row_bad_ = row_nonnumber_ = false;
      row_nested_ = false;
    } else {
      row_nested_ = true;
    }
  }
  void list_close() {
    --list_depth_;
    if (list_depth_ == 0) {
      in_list_ = false;
      add(YAML::Node(YAML::NodeType::Sequence), 0, "");
      return;
    }
    if (list_depth_ != 1) return;
    if (row_nested_ || row_n_ != 6)
      list_bad(std::string("expected ") + kRowWhat + ", got '" + row_text() + "'");
    else if (row_nonnumber_ || !std::all_of(row_.begin(), row_.end(), [](double x) { return std::isfinite(x); }))
      list_bad(std::string("expected finite numbers: ") + kRowWhat + ", got '" + row_text() + "'");
    push_row(row_);
  }
  void push_row(const std::array<double, 6>& row) {
    if (list_.size() < kMaxListRows) {
      list_.push_back(row);
    } else if (!list_full_) {
      list_full_ = true;
      list_error_key_ = "particles.list";
      list_error_ = "more than " + std::to_string(kMaxListRows) + " discs (the bound of pile.count)";
    }
  }

  // The row as it was written, for a message.
  std::string row_text() const {
    std::string t;
    for (int c = 0; c < std::min<int>(row_n_, int(row_vals_.size())); ++c) t += (c ? ", " : "") + row_vals_[c];
    if (row_nested_ || row_n_ > int(row_vals_.size())) t += ", ...";
    if (t.size() > 57) t = t.substr(0, 57) + "...";
    return "[" + t + "]";
  }

  static constexpr const char* kRowWhat = "[x, y, r, vx, vy, omega]";
  static constexpr std::size_t kMaxTreeNodes = 500000;
  static constexpr std::size_t kMaxListRows = 2000000;  // pile.count's bound
  bool list_full_ = false;
  std::size_t nodes_ = 0;
  bool fast_list_;
  std::string base_;
  YAML::Node root_;
  std::vector<Frame> stack_;
  std::unordered_map<YAML::anchor_t, YAML::Node> anchors_;
  bool in_list_ = false, list_found_ = false;
  int list_depth_ = 0;
  std::vector<std::array<double, 6>> list_;
  std::array<double, 6> row_{};
  int row_n_ = 0;
  bool row_bad_ = false, row_nonnumber_ = false, row_nested_ = false;
  std::array<std::string, 7> row_vals_;
  std::string list_error_key_, list_error_;
};

struct Document {
  YAML::Node root;
  bool fast_list = false;  // particles.list came through TreeBuilder's fast path
  std::vector<std::array<double, 6>> list;
  std::string list_error_key, list_error;
};

// One YAML document (the first, as YAML::Load); an empty text is a null root.
Document parse_yaml(const std::string& text, bool fast_list, const std::string& what,
                    const std::string& base = "") {
  // YAML text holds no NUL; yaml-cpp reads one as the end of the stream and
  // would drop what follows it unread.
  if (const auto z = text.find('\0'); z != std::string::npos)
    throw SceneError(what, "not valid YAML: a NUL byte at byte " + std::to_string(z) + " (a binary file?)");
  std::istringstream in(text);
  TreeBuilder b(fast_list, base);
  try {
    YAML::Parser parser(in);
    parser.HandleNextDocument(b);
  } catch (const YAML::Exception& e) {
    throw SceneError(what, std::string("not valid YAML: ") + e.what());
  }
  Document d;
  d.root = b.root();
  d.fast_list = b.has_list();
  d.list = std::move(b.list());
  d.list_error_key = b.list_error_key();
  d.list_error = b.list_error();
  return d;
}

void check_known(const YAML::Node& node, const std::string& prefix) {
  if (!node.IsMap()) {
    if (prefix.empty())
      throw SceneError("<root>", std::string("a scene is a mapping of keys (see config/paper.yaml), got ") +
                                     (node.IsNull() ? "an empty document" : node.IsSequence() ? "a list" : "a scalar"));
    throw SceneError(prefix, "expected a mapping of keys");
  }
  for (const auto& kv : node) {
    // YAML allows any node as a key ("? [a, b]: 1"); scene keys are names.
    if (!kv.first.IsScalar())
      throw SceneError(prefix.empty() ? "<root>" : prefix, "a key must be a plain name, got '" + text_of(kv.first) + "'");
    const std::string name = kv.first.Scalar();
    const std::string path = prefix.empty() ? name : prefix + "." + name;
    // "pile.count" as one key would pass for the schema's path but never be read.
    if (name.find('.') != std::string::npos || name.empty())
      throw SceneError(path, "unknown key (see config/paper.yaml for the schema)");
    if (find_key(path)) continue;
    if (is_section(path) || is_removed_section(path)) {
      check_known(kv.second, path);
      continue;
    }
    if (const RemovedKey* gone = find_removed(path)) throw SceneError(path, gone->why);
    throw SceneError(path, "unknown key (see config/paper.yaml for the schema)");
  }
}

// Navigates a dotted path, creating maps on the way (for overrides).
void set_path(YAML::Node root, const std::string& key, const YAML::Node& value) {
  std::vector<std::string> parts;
  std::stringstream ss(key);
  for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
  if (parts.empty()) throw SceneError(key, "empty key in override");
  // Entries are replaced, never assigned through: assigning to a Node
  // overwrites the node itself, which an alias (k_s: *k) may share.
  auto replace = [](YAML::Node map, const std::string& name, const YAML::Node& v) {
    map.remove(name);
    map.force_insert(name, v);
  };
  YAML::Node at;
  at.reset(root);
  for (size_t k = 0; k + 1 < parts.size(); ++k) {
    const YAML::Node& cat = at;
    const YAML::Node found = cat[parts[k]];  // invalid (not just undefined) when missing
    YAML::Node next;
    if (!found.IsDefined() || found.IsNull()) {
      next.reset(YAML::Node(YAML::NodeType::Map));
      replace(at, parts[k], next);
    } else if (!found.IsMap()) {
      throw SceneError(key, "override goes inside a non-mapping value");
    } else {
      next.reset(found);
    }
    at.reset(next);
  }
  replace(at, parts.back(), value);
}

class Reader {
 public:
  explicit Reader(const Document& doc) : root_(doc.root), doc_(doc) {}

  // The node at a key, or its default. Walks read-only handles: indexing a
  // non-const Node inserts, and assigning one overwrites what it refers to.
  YAML::Node get(const SchemaKey& k) const {
    std::stringstream ss(k.key);
    YAML::Node n;
    n.reset(root_);
    for (std::string p; std::getline(ss, p, '.');) {
      if (!n.IsMap()) return YAML::Load(k.fallback);
      const YAML::Node& cn = n;
      const YAML::Node c = cn[p];
      if (!c.IsDefined()) return YAML::Load(k.fallback);
      n.reset(c);
    }
    return n;
  }

  // particles.list, read straight to numbers by TreeBuilder unless an
  // override replaced it.
  const Document& doc() const { return doc_; }

  const SchemaKey& schema(const char* key) const {
    const SchemaKey* k = find_key(key);
    if (!k) throw std::logic_error(std::string("no schema key ") + key);
    return *k;
  }

  double number(const char* key) const {
    const SchemaKey& k = schema(key);
    const YAML::Node n = get(k);
    double v = 0;
    std::ostringstream want;
    want << "expected "
         << (k.type == KeyType::kInteger         ? "an integer"
             : k.type == KeyType::kNumberOrAuto  ? "auto or a number"
             : std::string(k.fallback) == "profile" ? "profile or a number"
                                                   : "a number")
         << " in ["
         << k.min << ", " << k.max << "]" << (std::string(k.unit) != "-" ? std::string(" ") + k.unit : "");
    bool ok = n.IsScalar();
    if (ok) {
      try { v = n.as<double>(); } catch (const YAML::Exception&) { ok = false; }
    }
    if (!ok || !std::isfinite(v) || v < k.min || v > k.max ||
        (k.type == KeyType::kInteger && v != std::floor(v)))
      throw SceneError(key, want.str() + ", got '" + text_of(n) + "'");
    return v;
  }

  long long integer(const char* key) const { return (long long)number(key); }

  bool boolean(const char* key) const {
    const YAML::Node n = get(schema(key));
    try {
      if (n.IsScalar()) return n.as<bool>();
    } catch (const YAML::Exception&) {
    }
    throw SceneError(key, "expected true or false, got '" + text_of(n) + "'");
  }

  std::string choice(const char* key) const {
    const SchemaKey& k = schema(key);
    const YAML::Node n = get(k);
    if (n.IsScalar()) {
      const std::string v = n.Scalar();
      std::stringstream ss(k.choices);
      for (std::string c; std::getline(ss, c, '|');)
        if (c == v) return v;
    }
    throw SceneError(key, std::string("expected one of ") + k.choices + ", got '" + text_of(n) + "'");
  }

  // A list of rows of exactly `width` finite numbers.
  std::vector<std::vector<double>> rows(const char* key, size_t width, size_t min_rows,
                                        const char* what) const {
    const YAML::Node n = get(schema(key));
    if (!n.IsSequence()) throw SceneError(key, std::string("expected a list of ") + what);
    std::vector<std::vector<double>> out;
    size_t r = 0;
    for (const auto& item : n) out.push_back(row(key, item, width, r++, what));
    if (out.size() < min_rows) {
      std::ostringstream os;
      os << "expected at least " << min_rows << " entries of " << what << ", got " << out.size();
      throw SceneError(key, os.str());
    }
    return out;
  }

  static std::vector<double> row(const std::string& key, const YAML::Node& n, size_t width,
                                 size_t index, const char* what) {
    std::ostringstream where;
    where << key << "[" << index << "]";
    if (!n.IsSequence() || n.size() != width)
      throw SceneError(where.str(), std::string("expected ") + what + ", got '" + text_of(n) + "'");
    std::vector<double> v;
    for (size_t c = 0; c < width; ++c) {
      double x = NAN;
      try { x = n[c].as<double>(); } catch (const YAML::Exception&) {}
      if (!std::isfinite(x))
        throw SceneError(where.str(), std::string("expected finite numbers: ") + what + ", got '" + text_of(n) + "'");
      v.push_back(x);
    }
    return v;
  }

  const YAML::Node& root() const { return root_; }

  // The scene (or an override) sets `key` itself, not by its default.
  bool given(const char* key) const {
    std::stringstream ss(key);
    YAML::Node n;
    n.reset(root_);
    for (std::string p; std::getline(ss, p, '.');) {
      if (!n.IsMap()) return false;
      const YAML::Node& cn = n;
      const YAML::Node c = cn[p];
      if (!c.IsDefined()) return false;
      n.reset(c);
    }
    return true;
  }

 private:
  YAML::Node root_;
  const Document& doc_;
};

void require(bool ok, const char* key, const std::string& msg) {
  if (!ok) throw SceneError(key, msg);
}

// check_centres: look for two listed discs on one centre (a sort of the
// list), which a candidate built on an already checked list skips.
Scene build_scene(const Reader& r, bool check_centres = true) {
  Scene s;
  Material& m = s.model.material;
  m.density = r.number("material.density");
  m.friction_particle = r.number("material.friction_particle");
  m.friction_bucket = r.number("material.friction_bucket");
  m.friction_wall = r.number("material.friction_wall");
  m.k_n = r.number("material.k_n");
  m.k_s = r.number("material.k_s");
  m.eta_n = r.number("material.eta_n");
  m.eta_s = r.number("material.eta_s");
  m.air_drag = r.number("material.air_drag");
  m.no_tension = r.boolean("material.no_tension");
  m.rolling_friction = r.number("material.rolling_friction");
  m.rolling_damping_ratio = r.number("material.rolling_damping_ratio");
  m.mass_model = r.choice("material.mass_model") == "disc" ? MassModel::kDisc : MassModel::kSphere;
  m.thickness = r.number("material.thickness");
  s.model.gravity = Vec2(0.0, -r.number("gravity"));
  // time.dt and sleep.speed default to `profile`: numerics.profile's value
  // (paper: Table 1's dt and SleepParams' speed), so a profile set by an
  // override changes them as it does in a scene that leaves them out.
  auto from_profile = [&](const char* key) {
    const YAML::Node n = r.get(r.schema(key));
    return n.IsScalar() && n.Scalar() == "profile";
  };
  const YAML::Node dt_node = r.get(r.schema("time.dt"));
  const bool dt_auto = dt_node.IsScalar() && dt_node.Scalar() == "auto";
  const bool dt_profile = from_profile("time.dt");
  s.model.dt = dt_auto ? 1e-9 : dt_profile ? Model{}.dt : r.number("time.dt");
  s.duration = r.number("time.duration");

  s.use_pile = r.choice("particles.source") == "pile";
  PileSpec& p = s.pile;
  p.count = int(r.integer("pile.count"));
  p.diameter = r.number("pile.diameter");
  p.size_spread = r.number("pile.size_spread");
  p.slope_deg = r.number("pile.slope_deg");
  p.packing = r.choice("pile.packing") == "random" ? Packing::kRandom : Packing::kHex;
  const bool bidisperse = r.choice("pile.size_distribution") == "bidisperse";
  p.size_distribution = bidisperse ? SizeDistribution::kBidisperse : SizeDistribution::kUniform;
  p.size_ratio = r.number("pile.size_ratio");
  p.large_fraction = r.number("pile.large_fraction");
  if (s.use_pile && bidisperse) {
    require(p.packing == Packing::kRandom, "pile.size_distribution", "bidisperse needs pile.packing random (a lattice is monodisperse)");
    require(p.size_ratio > 1, "pile.size_ratio", "must exceed 1 (1 is monodisperse: use size_distribution uniform)");
    require(p.large_fraction > 0 && p.large_fraction < 1, "pile.large_fraction", "must be in (0, 1), ends excluded");
  }
  p.seed = uint64_t(r.integer("pile.seed"));
  p.toe_x = r.number("pile.toe_x");
  p.floor_y = r.number("pile.floor_y");
  p.settle_time = r.number("pile.settle_time");
  p.settle_speed = r.number("pile.settle_speed");
  // The list is checked under either source, so a file that a later
  // --set particles.source=list would run holds no malformed rows.
  {
    const Document& d = r.doc();
    std::vector<std::array<double, 6>> parsed;
    if (d.fast_list) {
      if (!d.list_error.empty()) throw SceneError(d.list_error_key, d.list_error);
    } else {
      for (const auto& v : r.rows("particles.list", 6, 0, "[x, y, r, vx, vy, omega]"))
        parsed.push_back({v[0], v[1], v[2], v[3], v[4], v[5]});
    }
    const auto& listed = d.fast_list ? d.list : parsed;
    for (std::size_t i = 0; i < listed.size(); ++i)
      require(listed[i][2] > 0, "particles.list", "every radius must be positive (entry " + std::to_string(i) + ")");
    if (!s.use_pile) {
      require(!listed.empty(), "particles.list", "expected at least 1 entries of [x, y, r, vx, vy, omega], got 0");
      s.particles = listed;
      if (check_centres) check_distinct_centres(s);
    }
  }

  const YAML::Node walls = r.get(r.schema("walls"));
  s.walls_auto = walls.IsScalar() && walls.Scalar() == "auto";
  if (!s.walls_auto) {
    require(walls.IsSequence(), "walls", "expected auto or a list of polylines [[x, y], ...]");
    for (size_t w = 0; w < walls.size(); ++w) {
      const std::string key = "walls[" + std::to_string(w) + "]";
      if (!walls[w].IsSequence() || walls[w].size() < 2)
        throw SceneError(key, "expected a polyline of at least 2 points [[x, y], ...]");
      Polyline pl;
      for (size_t k = 0; k < walls[w].size(); ++k) {
        const auto v = Reader::row(key, walls[w][k], 2, k, "[x, y]");
        pl.points.emplace_back(v[0], v[1]);
      }
      s.model.walls.push_back(pl);
    }
  }

  s.model.has_bucket = r.boolean("bucket.enabled");
  s.model.bucket.outline.points.clear();  // the file's shape replaces the default one
  for (const auto& v : r.rows("bucket.shape", 2, 3, "[x, y]"))
    s.model.bucket.outline.points.emplace_back(v[0], v[1]);
  require(s.model.bucket.outline.points[0].norm() < 1e-12, "bucket.shape",
          "the first point is the tip and must be the origin [0, 0]");
  require(s.model.bucket.bottom_length() > 0, "bucket.shape", "the bottom plate (points 0-1) has zero length");
  s.model.bucket.width = r.number("bucket.width");

  const std::string plan = r.choice("motion.plan");
  s.motion = plan == "scoop" ? MotionKind::kScoop : plan == "waypoints" ? MotionKind::kWaypoints : MotionKind::kNone;
  s.penetration_speed = r.number("motion.penetration_speed");
  s.lift_speed = r.number("motion.lift_speed");
  s.lift_angle_deg = r.number("motion.lift_angle_deg");
  require(s.lift_angle_deg > p.slope_deg, "motion.lift_angle_deg", "must exceed pile.slope_deg");
  s.depth = r.number("motion.depth");
  s.start_gap = r.number("motion.start_gap");
  // Checked under any plan, as particles.list is under any source.
  const auto waypoint_rows = r.rows("motion.waypoints", 4, s.motion == MotionKind::kWaypoints ? 1 : 0, "[t, x, y, angle]");
  if (s.motion == MotionKind::kWaypoints) {
    for (const auto& v : waypoint_rows) s.waypoints.push_back({v[0], {v[1], v[2], v[3]}});
    const std::string bad = Trajectory(s.waypoints).validate();
    require(bad.empty(), "motion.waypoints", bad);
  }

  s.force_rate = r.number("output.force_rate");
  s.particle_rate = r.number("output.particle_rate");
  s.regions.still_d = r.number("regions.still_d");
  s.regions.follow_d = r.number("regions.follow_d");
  s.regions.follow_angle_deg = r.number("regions.follow_angle_deg");
  s.regions.plane_residual_d = r.number("regions.plane_residual_d");
  s.earthmoving.phi_deg = r.number("earthmoving.phi_deg");
  s.earthmoving.blade_angle_deg = r.number("earthmoving.blade_angle_deg");
  s.earthmoving.bin_width = r.number("earthmoving.bin_width");
  Domain& d = s.model.domain;
  d.x_min = r.number("domain.x_min");
  d.x_max = r.number("domain.x_max");
  d.y_min = r.number("domain.y_min");
  d.y_max = r.number("domain.y_max");
  require(d.x_max > d.x_min, "domain.x_max", "must exceed domain.x_min");
  require(d.y_max > d.y_min, "domain.y_max", "must exceed domain.y_min");
  check_physical_sizes(s);
  s.model.neighbour.skin = r.number("neighbour.skin");
  s.model.neighbour.rebuild_every = int(r.integer("neighbour.rebuild_every"));
  s.model.parallel.threads = int(r.integer("parallel.threads"));
  s.model.parallel.min_contacts = int(r.integer("parallel.min_contacts"));
  SleepParams& sl = s.model.sleep;
  sl.enabled = r.boolean("sleep.enabled");
  const bool speed_profile = from_profile("sleep.speed");
  sl.speed = speed_profile ? SleepParams{}.speed : r.number("sleep.speed");
  sl.time = r.number("sleep.time");
  sl.bucket_margin = r.number("sleep.bucket_margin");
  sl.wake_force = r.number("sleep.wake_force");
  // energy.track defaults to `program`: the program that runs the scene
  // chooses (dem_run tallies; the node, predictor and benchmarks do not).
  const YAML::Node track = r.get(r.schema("energy.track"));
  s.energy_track_by_program = track.IsScalar() && track.Scalar() == "program";
  try {
    s.model.energy.track = s.energy_track_by_program ? EnergyParams{}.track : r.boolean("energy.track");
  } catch (const SceneError&) {
    throw SceneError("energy.track", "expected true, false or program, got '" + text_of(track) + "'");
  }

  // The slice the 2D run stands for: a disc layer for spheres, the disc
  // thickness for discs; a listed pile's layer is its mean diameter.
  const YAML::Node st_node = r.get(r.schema("material.slice_thickness"));
  if (st_node.IsScalar() && st_node.Scalar() == "auto") {
    if (m.mass_model == MassModel::kDisc) {
      s.model.slice_thickness = m.thickness;
    } else if (s.use_pile) {
      s.model.slice_thickness = p.diameter;
    } else {
      double sum = 0;
      for (const auto& q : s.particles) sum += 2.0 * q[2];
      s.model.slice_thickness = sum / double(s.particles.size());
    }
  } else {
    s.model.slice_thickness = r.number("material.slice_thickness");
  }

  // Discs outside the domain are removed on the first step: a pile or a
  // list that starts there cannot mean anything.
  if (s.use_pile) {
    const double back = pile_back_x(p), top = p.floor_y + pile_height(p);
    auto outside = [&](const char* key, const char* what, double v, double lo, double hi) {
      if (!(v > lo && v < hi)) {
        std::ostringstream os;
        os << what << " " << v << " m lies outside the domain (" << lo << ", " << hi
           << ") m: its discs would be removed on the first step";
        throw SceneError(key, os.str());
      }
    };
    outside("pile.toe_x", "the pile's toe at x =", p.toe_x, d.x_min, d.x_max);
    outside("pile.toe_x", "the pile's back wall at x =", back, d.x_min, d.x_max);
    outside("pile.floor_y", "the floor at y =", p.floor_y, d.y_min, d.y_max);
    outside("pile.floor_y", "the pile's top at y =", top, d.y_min, d.y_max);
  } else {
    for (std::size_t i = 0; i < s.particles.size(); ++i) {
      const auto& q = s.particles[i];
      if (q[0] < d.x_min || q[0] > d.x_max || q[1] < d.y_min || q[1] > d.y_max) {
        std::ostringstream os;
        os << "disc at (" << q[0] << ", " << q[1] << ") m lies outside the domain [" << d.x_min << ", "
           << d.x_max << "] x [" << d.y_min << ", " << d.y_max << "] m: it would be removed on the first step";
        throw SceneError("particles.list[" + std::to_string(i) + "]", os.str());
      }
    }
  }

  GuardParams& g = s.guard;
  g.policy = r.choice("guard.policy") == "stop" ? GuardPolicy::kStop : GuardPolicy::kRecover;
  g.max_overlap_ratio = r.number("guard.max_overlap_ratio");
  g.max_bucket_speed = r.number("guard.max_bucket_speed");
  g.max_bucket_rate = r.number("guard.max_bucket_rate");
  s.max_removed_fraction = r.number("guard.max_removed_fraction");
  s.allow_unsafe_dt = r.boolean("time.allow_unsafe_dt");
  // The lightest disc sets the critical time step.
  double r_min = pile_min_radius(p);
  if (!s.use_pile) {
    r_min = INFINITY;
    for (const auto& q : s.particles) r_min = std::min(r_min, q[2]);
  }
  // numerics.profile fast: what the scene leaves to the profile follows the
  // time step (docs/stability.md, "The fast profile").
  const bool fast = r.choice("numerics.profile") == "fast";
  s.model.profile = fast ? Profile::kFast : Profile::kPaper;
  if (fast && dt_profile) s.model.dt = timestep_limits(s.model, r_min).safe;
  if (dt_auto) {
    // A tenth of the lightest pair's contact period, within the guard's limit.
    const TimestepLimits lim = timestep_limits(s.model, r_min);
    s.model.dt = std::min(lim.contact_time / kAutoDtDivisor, lim.safe);
  }
  const std::string dt_problem = check_timestep(s.model, r_min);
  if (!dt_problem.empty()) {
    if (!s.allow_unsafe_dt) throw SceneError("time.dt", dt_problem);
    s.dt_warning = "accepted with time.allow_unsafe_dt: " + dt_problem;
  }
  // A force sample averages whole steps (sampler.h): more than one per step
  // has nothing to average, and the sampler refuses it only after settling.
  if (!(1.0 / s.force_rate >= s.model.dt)) {
    std::ostringstream os;
    os << "expected at most 1 / time.dt = " << 1.0 / s.model.dt << " Hz (one sample per DEM step), got "
       << s.force_rate << " Hz";
    throw SceneError("output.force_rate", os.str());
  }
  if (fast) {
    g.check_interval = fast_check_interval(s.model.dt);
    double depth = pile_height(p), diameter = p.diameter;
    if (!s.use_pile) {
      double lo = INFINITY, hi = -INFINITY, sum = 0;
      for (const auto& q : s.particles) {
        lo = std::min(lo, q[1] - q[2]);
        hi = std::max(hi, q[1] + q[2]);
        sum += 2.0 * q[2];
      }
      depth = hi - lo;
      diameter = sum / double(s.particles.size());
    }
    if (speed_profile) sl.speed = fast_sleep_speed(s.model, r_min, depth, diameter);
  }
  return s;
}

Scene load_checked(Document& doc, const std::vector<std::string>& overrides, bool check_centres = true) {
  YAML::Node root = doc.root;
  check_known(root, "");
  for (const std::string& o : overrides) {
    const auto eq = o.find('=');
    if (eq == std::string::npos || eq == 0)
      throw SceneError(o, "override must be key=value");
    const std::string key = o.substr(0, eq);
    if (const RemovedKey* gone = find_removed(key)) throw SceneError(key, gone->why);
    if (!find_key(key)) throw SceneError(key, "unknown key in override");
    Document value = parse_yaml(o.substr(eq + 1), key == "particles.list", key, key);
    if (key == "particles.list") {  // the override's list replaces the file's
      doc.fast_list = value.fast_list;
      doc.list = std::move(value.list);
      doc.list_error_key = value.list_error_key;
      doc.list_error = value.list_error;
    }
    set_path(root, key, value.root);
  }
  return build_scene(Reader(doc), check_centres);
}

}  // namespace

Scene load_scene_text(const std::string& yaml, const std::vector<std::string>& overrides) {
  // Every check below throws SceneError itself; this only keeps a yaml-cpp
  // exception from a structure nobody foresaw inside the documented contract.
  try {
    Document doc = parse_yaml(yaml, true, "<file>");
    return load_checked(doc, overrides);
  } catch (const YAML::Exception& e) {
    throw SceneError("<file>", std::string("unexpected YAML structure: ") + e.what());
  }
}

std::string read_scene_file(const std::string& path) {
  try {
    return read_regular_file(path, kMaxSceneBytes, Links::kFollow);
  } catch (const FileError& e) {
    throw FileError(e.kind(), std::string("scene file: ") + e.what());
  }
}

Scene load_scene_file(const std::string& path, const std::vector<std::string>& overrides) {
  return load_scene_text(read_scene_file(path), overrides);
}

std::string check_settle_steps(const Scene& scene) {
  const double steps = scene.use_pile ? std::round(scene.pile.settle_time / scene.model.dt) : 0.0;
  const double disc_steps = steps * double(scene.pile.count);
  std::ostringstream os;
  if (steps > kMaxSettleSteps || std::isnan(steps)) {
    os << "settling the pile takes up to " << steps << " steps (pile.settle_time " << scene.pile.settle_time
       << " s / time.dt " << scene.model.dt << " s), more than " << kMaxSettleSteps;
  } else if (disc_steps > kMaxSettleDiscSteps) {
    os << "settling the pile takes up to " << disc_steps << " disc-steps (pile.count " << scene.pile.count
       << " x pile.settle_time " << scene.pile.settle_time << " s / time.dt " << scene.model.dt
       << " s), more than " << kMaxSettleDiscSteps;
  }
  return os.str();
}


// ---------------------------------------------------------------- candidates
// (candidates.h) Here, so a candidates file goes through the same YAML tree
// builder (duplicate keys refused) and the same scene checks as a scene.

namespace {

// "" when `id` can name a candidate: a plain file name (its forces.csv's
// folder), a field of candidates.csv and a JSON string in summary.json.
std::string check_candidate_id(const std::string& id) {
  const std::string bad = check_plain_name(id);
  if (!bad.empty()) return bad;
  if (id.find_first_of(",\"") != std::string::npos)
    return "a name may not contain ',' or '\"' (it is a field of candidates.csv)";
  try {
    (void)nlohmann::json(id).dump();
  } catch (const nlohmann::json::exception&) {
    return "a name must be UTF-8 text (summary.json gives it as JSON)";
  }
  return "";
}

std::string entry_name(std::size_t k, const std::string& id) {
  return "candidates[" + std::to_string(k) + "]" + (id.empty() ? "" : " (id '" + id + "')");
}

}  // namespace

std::vector<CandidateMotion> load_candidates_text(const std::string& text, const std::string& scene_yaml,
                                                  const std::vector<std::string>& overrides) {
  Document doc;
  try {
    doc = parse_yaml(text, false, "<candidates>", "candidates");
  } catch (const SceneError& e) {
    throw CandidatesError("candidates file: " + e.key() + ": " +
                          std::string(e.what()).substr(std::string("scene key '").size() + e.key().size() + 3));
  } catch (const YAML::Exception& e) {
    throw CandidatesError(std::string("candidates file: not YAML: ") + e.what());
  }
  const YAML::Node& root = doc.root;
  if (!root.IsSequence()) throw CandidatesError("candidates file: the root must be a list of {id, motion} entries");
  if (root.size() == 0) throw CandidatesError("candidates file: the list is empty");
  if (root.size() > kMaxCandidates)
    throw CandidatesError("candidates file: " + std::to_string(root.size()) + " entries, more than " +
                          std::to_string(kMaxCandidates));
  // The scene is parsed once, not once per candidate (a large listed pile
  // made that the whole cost): every candidate applies its block to a copy
  // of that tree and its rows. The first one checks the list whole.
  Document base;
  try {
    base = parse_yaml(scene_yaml, true, "<file>");
  } catch (const SceneError& e) {
    throw CandidatesError(std::string("the scene: ") + e.what());
  }
  std::vector<CandidateMotion> out;
  std::unordered_set<std::string> ids;
  for (std::size_t k = 0; k < root.size(); ++k) {
    const YAML::Node e = root[k];
    std::string id;
    if (!e.IsMap()) throw CandidatesError(entry_name(k, id) + ": expected a mapping {id, motion}");
    // The id names the entry in every message once it is a usable name.
    if (e["id"] && e["id"].IsScalar() && check_candidate_id(e["id"].Scalar()).empty()) id = e["id"].Scalar();
    for (const auto& kv : e) {
      const std::string key = kv.first.Scalar();
      if (key != "id" && key != "motion")
        throw CandidatesError(entry_name(k, id) + ": unknown key '" + key + "' (an entry has id and motion)");
    }
    if (!e["id"] || !e["id"].IsScalar()) throw CandidatesError(entry_name(k, "") + ": key 'id': expected a name");
    const std::string bad = check_candidate_id(e["id"].Scalar());
    if (!bad.empty()) throw CandidatesError(entry_name(k, "") + ": key 'id': " + bad);
    if (!ids.insert(id).second) throw CandidatesError(entry_name(k, id) + ": key 'id': given to another candidate");
    if (!e["motion"] || !e["motion"].IsMap())
      throw CandidatesError(entry_name(k, id) + ": key 'motion': expected a mapping of motion.* scene keys");
    std::vector<std::string> sets = overrides;
    for (const auto& kv : e["motion"]) {
      const std::string key = "motion." + kv.first.Scalar();
      if (!find_key(key)) throw CandidatesError(entry_name(k, id) + ": unknown key '" + key + "'");
      YAML::Emitter em;
      em << YAML::Flow << kv.second;
      sets.push_back(key + "=" + em.c_str());
    }
    try {
      Document d;
      d.root = YAML::Clone(base.root);
      d.fast_list = base.fast_list;
      d.list = base.list;
      d.list_error_key = base.list_error_key;
      d.list_error = base.list_error;
      Scene sc = load_checked(d, sets, out.empty());
      if (!sc.model.has_bucket)
        throw CandidatesError("candidates file: the scene's bucket.enabled is false: no candidate's motion would "
                              "move anything");
      // A key the candidate's plan does not read is a mistake (waypoints
      // without plan: waypoints ran the scene's scoop instead, unsaid).
      for (const auto& kv : e["motion"]) {
        const std::string key = kv.first.Scalar();
        const bool scoop_key = key == "penetration_speed" || key == "lift_speed" || key == "lift_angle_deg" ||
                               key == "depth" || key == "start_gap";
        const char* plan = sc.motion == MotionKind::kScoop ? "scoop" : sc.motion == MotionKind::kWaypoints ? "waypoints" : "none";
        if ((key == "waypoints" && sc.motion != MotionKind::kWaypoints) || (scoop_key && sc.motion != MotionKind::kScoop))
          throw CandidatesError(entry_name(k, id) + ": key 'motion." + key + "': not read by motion.plan " + plan +
                                " (" + (key == "waypoints" ? "give plan: waypoints" : "it sets a scoop") + ")");
      }
      // The batch runs on the base scene's discs: a list per candidate would
      // hold K copies of it.
      std::vector<std::array<double, 6>>().swap(sc.particles);
      out.push_back(CandidateMotion{id, std::move(sc)});
    } catch (const SceneError& err) {
      throw CandidatesError(entry_name(k, id) + ": " + err.what());
    } catch (const YAML::Exception& err) {
      throw CandidatesError(entry_name(k, id) + ": scene key '<file>': unexpected YAML structure: " + err.what());
    }
  }
  return out;
}

std::vector<CandidateMotion> load_candidates_file(const std::string& path, const std::string& scene_yaml,
                                                  const std::vector<std::string>& overrides) {
  std::string text;
  try {
    text = read_regular_file(path, kMaxCandidatesBytes, Links::kFollow);
  } catch (const FileError& e) {
    throw FileError(e.kind(), std::string("candidates file: ") + e.what());
  }
  return load_candidates_text(text, scene_yaml, overrides);
}

}  // namespace loader_dem
