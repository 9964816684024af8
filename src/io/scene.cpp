// YAML scene loading. All checking happens here, before anything is built:
// a bad scene is rejected whole with the key that is wrong.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "loader_dem/scene_file.h"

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

std::string text_of(const YAML::Node& n) {
  if (n.IsScalar()) return n.Scalar();
  YAML::Emitter e;
  e << YAML::Flow << n;
  std::string s = e.c_str();
  return s.size() > 60 ? s.substr(0, 57) + "..." : s;
}

void check_known(const YAML::Node& node, const std::string& prefix) {
  if (!node.IsMap()) {
    if (prefix.empty() && node.IsNull()) return;
    throw SceneError(prefix.empty() ? "<root>" : prefix, "expected a mapping of keys");
  }
  for (const auto& kv : node) {
    // YAML allows any node as a key ("? [a, b]: 1"); scene keys are names.
    if (!kv.first.IsScalar())
      throw SceneError(prefix.empty() ? "<root>" : prefix, "a key must be a plain name, got '" + text_of(kv.first) + "'");
    const std::string name = kv.first.Scalar();
    const std::string path = prefix.empty() ? name : prefix + "." + name;
    if (find_key(path)) continue;
    if (is_section(path)) {
      check_known(kv.second, path);
      continue;
    }
    throw SceneError(path, "unknown key (see config/paper.yaml for the schema)");
  }
}

// Navigates a dotted path, creating maps on the way (for overrides).
void set_path(YAML::Node root, const std::string& key, const YAML::Node& value) {
  std::vector<std::string> parts;
  std::stringstream ss(key);
  for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
  if (parts.empty()) throw SceneError(key, "empty key in override");
  std::vector<YAML::Node> chain{root};
  for (size_t k = 0; k + 1 < parts.size(); ++k) {
    YAML::Node next = chain.back()[parts[k]];
    if (!next.IsDefined() || next.IsNull()) {
      chain.back()[parts[k]] = YAML::Node(YAML::NodeType::Map);
      next = chain.back()[parts[k]];
    } else if (!next.IsMap()) {
      throw SceneError(key, "override goes inside a non-mapping value");
    }
    chain.push_back(next);
  }
  chain.back()[parts.back()] = value;
}

class Reader {
 public:
  explicit Reader(const YAML::Node& root) : root_(root) {}

  YAML::Node get(const SchemaKey& k) const {
    std::stringstream ss(k.key);
    YAML::Node n = YAML::Clone(root_);
    for (std::string p; std::getline(ss, p, '.');) {
      if (!n.IsMap()) return YAML::Load(k.fallback);
      YAML::Node c = n[p];
      if (!c.IsDefined()) return YAML::Load(k.fallback);
      n = c;
    }
    return n;
  }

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
    want << "expected " << (k.type == KeyType::kInteger ? "an integer" : "a number") << " in ["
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
    for (size_t r = 0; r < n.size(); ++r) out.push_back(row(key, n[r], width, r, what));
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

 private:
  YAML::Node root_;
};

void require(bool ok, const char* key, const std::string& msg) {
  if (!ok) throw SceneError(key, msg);
}

Scene build_scene(const Reader& r) {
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
  const YAML::Node dt_node = r.get(r.schema("time.dt"));
  const bool dt_auto = dt_node.IsScalar() && dt_node.Scalar() == "auto";
  s.model.dt = dt_auto ? 1e-9 : r.number("time.dt");
  s.duration = r.number("time.duration");

  s.use_pile = r.choice("particles.source") == "pile";
  PileSpec& p = s.pile;
  p.count = int(r.integer("pile.count"));
  p.diameter = r.number("pile.diameter");
  p.size_spread = r.number("pile.size_spread");
  p.slope_deg = r.number("pile.slope_deg");
  p.packing = r.choice("pile.packing") == "random" ? Packing::kRandom : Packing::kHex;
  p.seed = uint64_t(r.integer("pile.seed"));
  p.toe_x = r.number("pile.toe_x");
  p.floor_y = r.number("pile.floor_y");
  p.settle_time = r.number("pile.settle_time");
  p.settle_speed = r.number("pile.settle_speed");
  if (!s.use_pile) {
    for (const auto& v : r.rows("particles.list", 6, 1, "[x, y, r, vx, vy, omega]")) {
      require(v[2] > 0, "particles.list", "every radius must be positive");
      s.particles.push_back({v[0], v[1], v[2], v[3], v[4], v[5]});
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
  if (s.motion == MotionKind::kWaypoints) {
    for (const auto& v : r.rows("motion.waypoints", 4, 1, "[t, x, y, angle]"))
      s.waypoints.push_back({v[0], {v[1], v[2], v[3]}});
    const std::string bad = Trajectory(s.waypoints).validate();
    require(bad.empty(), "motion.waypoints", bad);
  }

  s.force_rate = r.number("output.force_rate");
  s.particle_rate = r.number("output.particle_rate");
  Domain& d = s.model.domain;
  d.x_min = r.number("domain.x_min");
  d.x_max = r.number("domain.x_max");
  d.y_min = r.number("domain.y_min");
  d.y_max = r.number("domain.y_max");
  require(d.x_max > d.x_min, "domain.x_max", "must exceed domain.x_min");
  require(d.y_max > d.y_min, "domain.y_max", "must exceed domain.y_min");
  s.model.neighbour.skin = r.number("neighbour.skin");
  s.model.neighbour.rebuild_every = int(r.integer("neighbour.rebuild_every"));
  s.model.parallel.threads = int(r.integer("parallel.threads"));
  s.model.parallel.min_contacts = int(r.integer("parallel.min_contacts"));
  s.model.numerics.contact_precision =
      r.choice("numerics.contact_precision") == "float" ? Precision::kFloat : Precision::kDouble;
  SleepParams& sl = s.model.sleep;
  sl.enabled = r.boolean("sleep.enabled");
  sl.speed = r.number("sleep.speed");
  sl.time = r.number("sleep.time");
  sl.bucket_margin = r.number("sleep.bucket_margin");
  sl.wake_force = r.number("sleep.wake_force");

  s.model.slice_thickness = m.mass_model == MassModel::kSphere ? p.diameter : m.thickness;

  GuardParams& g = s.guard;
  g.policy = r.choice("guard.policy") == "stop" ? GuardPolicy::kStop : GuardPolicy::kRecover;
  g.max_overlap_ratio = r.number("guard.max_overlap_ratio");
  g.max_bucket_speed = r.number("guard.max_bucket_speed");
  g.max_bucket_rate = r.number("guard.max_bucket_rate");
  s.allow_unsafe_dt = r.boolean("time.allow_unsafe_dt");
  // The lightest disc sets the critical time step.
  double r_min = 0.5 * p.diameter * (p.packing == Packing::kHex ? 1.0 - p.size_spread : 1.0 - 0.5 * p.size_spread);
  if (!s.use_pile) {
    r_min = INFINITY;
    for (const auto& q : s.particles) r_min = std::min(r_min, q[2]);
  }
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
  return s;
}

Scene load_checked(YAML::Node root, const std::vector<std::string>& overrides) {
  check_known(root, "");
  for (const std::string& o : overrides) {
    const auto eq = o.find('=');
    if (eq == std::string::npos || eq == 0)
      throw SceneError(o, "override must be key=value");
    const std::string key = o.substr(0, eq);
    if (!find_key(key)) throw SceneError(key, "unknown key in override");
    YAML::Node value;
    try {
      value = YAML::Load(o.substr(eq + 1));
    } catch (const YAML::Exception& e) {
      throw SceneError(key, std::string("override value is not valid YAML: ") + e.what());
    }
    set_path(root, key, value);
  }
  return build_scene(Reader(root));
}

}  // namespace

Scene load_scene_text(const std::string& yaml, const std::vector<std::string>& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw SceneError("<file>", std::string("not valid YAML: ") + e.what());
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  // Every check below throws SceneError itself; this only keeps a yaml-cpp
  // exception from a structure nobody foresaw inside the documented contract.
  try {
    return load_checked(root, overrides);
  } catch (const YAML::Exception& e) {
    throw SceneError("<file>", std::string("unexpected YAML structure: ") + e.what());
  }
}

Scene load_scene_file(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read scene file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return load_scene_text(ss.str(), overrides);
}

}  // namespace loader_dem
