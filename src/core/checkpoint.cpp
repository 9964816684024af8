#include "loader_dem/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <istream>
#include <ostream>
#include <sstream>
#include <type_traits>

#include "loader_dem/hash.h"
#include "loader_dem/safe_file.h"

namespace loader_dem {

namespace {

constexpr char kMagic[8] = {'L', 'D', 'E', 'M', 'C', 'K', 'P', '1'};
constexpr uint64_t kMaxParticles = 50'000'000;

struct Writer {
  std::ostream& o;
  template <class T> void pod(const T& v) { o.write(reinterpret_cast<const char*>(&v), sizeof v); }
  template <class T> void vec(const std::vector<T>& v) {
    pod(uint64_t(v.size()));
    if (!v.empty()) o.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(T)));
  }
};

struct Reader {
  std::istream& in;
  template <class T> T pod() {
    T v{};
    if (!in.read(reinterpret_cast<char*>(&v), sizeof v)) throw CheckpointError("checkpoint is truncated");
    return v;
  }
  template <class T> void vec(std::vector<T>& v, uint64_t limit) {
    const auto n = pod<uint64_t>();
    if (n > limit) throw CheckpointError("checkpoint array size " + std::to_string(n) + " is out of range");
    // Grow as the bytes arrive, so a corrupt size in a short file cannot
    // allocate more than about twice what the file really holds.
    constexpr uint64_t kChunk = (uint64_t(1) << 20) / sizeof(T) + 1;
    v.clear();
    for (uint64_t done = 0; done < n;) {
      const uint64_t m = std::min(kChunk, n - done);
      if (v.capacity() < done + m) v.reserve(std::max<uint64_t>(2 * v.capacity(), done + m));
      v.resize(done + m);
      if (!in.read(reinterpret_cast<char*>(v.data() + done), std::streamsize(m * sizeof(T))))
        throw CheckpointError("checkpoint is truncated");
      done += m;
    }
  }
};

bool finite_all(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

std::string num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

// The ranges a state the stepper produced always respects: a time a ROS
// stamp can carry, reached by `step` steps of at most dt (the guard only
// shrinks it); counts >= 0; discs inside the domain (the guard removes the
// ones that leave it) with a radius that fits in it; speeds and a bucket
// pose of physical size. A corrupted number outside them is refused here,
// before anything is replaced.
void check_ranges(const Model& m, const State& s) {
  if (!(s.time >= 0) || !(s.time <= kMaxCheckpointTime))
    throw CheckpointError("checkpoint time " + num(s.time) + " s is outside [0, " + num(kMaxCheckpointTime) +
                          "] s");
  if (s.step < 0) throw CheckpointError("checkpoint step count " + std::to_string(s.step) + " is negative");
  // Each step advances time by at most dt; rounding in the running sum stays
  // far below the relative 1e-6 allowed.
  if (s.time > double(s.step) * m.dt * (1 + 1e-6) + 1e-12)
    throw CheckpointError("checkpoint time " + num(s.time) + " s is more than its " + std::to_string(s.step) +
                          " steps of dt = " + num(m.dt) + " s can reach");
  if (s.step > 0 && !(s.time > 0))
    throw CheckpointError("checkpoint has " + std::to_string(s.step) + " steps but time 0");
  if (s.removed < 0 || uint64_t(s.removed) > kMaxParticles)
    throw CheckpointError("checkpoint removed-disc count " + std::to_string(s.removed) + " is out of range");
  const Domain& d = m.domain;
  const double extent = std::max(d.x_max - d.x_min, d.y_max - d.y_min);
  const size_t n = s.x.size();
  for (size_t k = 0; k < n; ++k) {
    if (!(s.x[k] >= d.x_min && s.x[k] <= d.x_max && s.y[k] >= d.y_min && s.y[k] <= d.y_max))
      throw CheckpointError("checkpoint disc " + std::to_string(k) + " at (" + num(s.x[k]) + ", " + num(s.y[k]) +
                            ") m lies outside the model's domain");
    if (!(s.radius[k] <= extent))
      throw CheckpointError("checkpoint disc " + std::to_string(k) + " radius " + num(s.radius[k]) +
                            " m is larger than the domain");
    if (!(std::hypot(s.vx[k], s.vy[k]) <= kMaxCheckpointSpeed) ||
        !(std::abs(s.omega[k]) * s.radius[k] <= kMaxCheckpointSpeed))
      throw CheckpointError("checkpoint disc " + std::to_string(k) + " moves faster than " +
                            num(kMaxCheckpointSpeed) + " m/s");
    if (!(s.rest_time[k] >= 0)) throw CheckpointError("checkpoint holds a negative rest time");
  }
  // A contact per pair at most: the pair list is sorted and unique, so this
  // only bounds a list whose size word was corrupted along with its pairs.
  if (n > 1 && s.pairs.size() > uint64_t(n) * uint64_t(n - 1) / 2)
    throw CheckpointError("checkpoint holds more particle contacts than disc pairs");
  for (size_t k = 0; k < s.anchor_x.size(); ++k)
    if (!(std::abs(s.anchor_x[k] - s.x[k]) <= extent) || !(std::abs(s.anchor_y[k] - s.y[k]) <= extent))
      throw CheckpointError("checkpoint neighbour anchors lie outside the domain");
  for (const BucketPose* b : {&s.bucket, &s.bucket_prev}) {
    // The bucket may sit outside the domain (parked), but not absurdly far.
    if (!(std::abs(b->x - 0.5 * (d.x_min + d.x_max)) <= 10 * extent) ||
        !(std::abs(b->y - 0.5 * (d.y_min + d.y_max)) <= 10 * extent) || !(std::abs(b->angle) <= 100.0))
      throw CheckpointError("checkpoint bucket pose (" + num(b->x) + ", " + num(b->y) + ", " + num(b->angle) +
                            ") is far outside the domain");
  }
}

}  // namespace

uint64_t model_fingerprint(const Model& m) {
  Fnv1a h(kStateHashBasis);
  const Material& a = m.material;
  for (double v : {a.density, a.friction_particle, a.friction_bucket, a.friction_wall, a.k_n, a.k_s,
                   a.eta_n, a.eta_s, a.air_drag, a.rolling_friction, a.rolling_damping_ratio,
                   a.thickness, double(a.no_tension), double(int(a.mass_model)), m.dt,
                   m.gravity.x(), m.gravity.y(), double(m.has_bucket)})
    h.pod(v);
  for (const auto& w : m.walls)
    for (const Vec2& p : w.points) { h.pod(p.x()); h.pod(p.y()); }
  for (const Vec2& p : m.bucket.outline.points) { h.pod(p.x()); h.pod(p.y()); }
  return h.h;
}

void write_checkpoint(std::ostream& out, const Model& model, const State& s) {
  Writer w{out};
  out.write(kMagic, sizeof kMagic);
  w.pod(model_fingerprint(model));
  w.pod(s.time); w.pod(s.step); w.pod(s.removed);
  State::for_each_disc_field([&](const char*, auto field) { w.vec(s.*field); });
  w.vec(s.pairs); w.vec(s.wall_pairs); w.vec(s.bucket_contacts); w.vec(s.anchor_x); w.vec(s.anchor_y);
  w.pod(s.bucket); w.pod(s.bucket_prev);
  if (!out) throw CheckpointError("checkpoint write failed");
}

State read_checkpoint(std::istream& in, const Model& model) {
  char magic[sizeof kMagic];
  if (!in.read(magic, sizeof magic) || std::memcmp(magic, kMagic, sizeof magic) != 0)
    throw CheckpointError("not a loader_dem checkpoint (bad magic)");
  Reader r{in};
  if (r.pod<uint64_t>() != model_fingerprint(model))
    throw CheckpointError("checkpoint was taken with a different model (material, dt, walls or bucket)");
  State s;
  s.time = r.pod<double>();
  s.step = r.pod<int64_t>();
  s.removed = r.pod<int64_t>();
  const uint64_t L = kMaxParticles;
  State::for_each_disc_field([&](const char*, auto field) { r.vec(s.*field, L); });
  r.vec(s.pairs, 20 * L); r.vec(s.wall_pairs, 20 * L); r.vec(s.bucket_contacts, 20 * L);
  r.vec(s.anchor_x, L); r.vec(s.anchor_y, L);
  s.bucket = r.pod<BucketPose>();
  s.bucket_prev = r.pod<BucketPose>();
  // Bytes past the end are another format or two files run together, not
  // something to ignore.
  if (in.peek() != std::char_traits<char>::eof())
    throw CheckpointError("checkpoint has bytes after its end (another version, or a damaged file)");

  const size_t n = s.x.size();
  bool same_length = true, finite = true;
  State::for_each_disc_field([&](const char*, auto field) {
    const auto& v = s.*field;
    same_length = same_length && v.size() == n;
    if constexpr (std::is_same_v<std::decay_t<decltype(v)>, std::vector<double>>) finite = finite && finite_all(v);
  });
  if (!same_length) throw CheckpointError("checkpoint particle arrays differ in length");
  if (!finite) throw CheckpointError("checkpoint holds non-finite particle values");
  for (size_t k = 0; k < n; ++k) {
    if (!(s.radius[k] > 0) || !(s.inv_mass[k] > 0) || !(s.inv_inertia[k] > 0))
      throw CheckpointError("checkpoint holds a non-positive radius or mass");
    if (s.asleep[k] > 1 || !std::isfinite(s.rest_time[k]))
      throw CheckpointError("checkpoint holds an invalid sleep flag or rest time");
    if (s.id[k] < 0 || (k > 0 && s.id[k] <= s.id[k - 1]) || s.id[k] == INT32_MAX)
      throw CheckpointError("checkpoint particle ids are not increasing");
  }
  // Static-wall candidates index the static segments; bucket contacts the
  // bucket's, which are numbered after them.
  const int n_static = model.static_segments();
  const int segs = n_static + std::max(0, model.bucket.outline.segments());
  for (size_t k = 0; k < s.pairs.size(); ++k) {
    const auto& c = s.pairs[k];
    if (c.i < 0 || c.j <= c.i || size_t(c.j) >= n || !std::isfinite(c.spring_t) || !std::isfinite(c.rolling_m))
      throw CheckpointError("checkpoint holds an invalid particle contact");
    if (k && !(std::make_pair(s.pairs[k - 1].i, s.pairs[k - 1].j) < std::make_pair(c.i, c.j)))
      throw CheckpointError("checkpoint particle contacts are not sorted");
  }
  for (const auto* v : {&s.wall_pairs, &s.bucket_contacts}) {
    const bool walls = v == &s.wall_pairs;
    const int lo = walls ? 0 : n_static, hi = walls ? n_static : segs;
    for (size_t k = 0; k < v->size(); ++k) {
      const auto& c = (*v)[k];
      if (c.i < 0 || size_t(c.i) >= n || c.segment < lo || c.segment >= hi || !std::isfinite(c.spring_t) ||
          !std::isfinite(c.rolling_m))
        throw CheckpointError("checkpoint holds an invalid wall contact");
      if (k && !(std::make_pair((*v)[k - 1].i, (*v)[k - 1].segment) < std::make_pair(c.i, c.segment)))
        throw CheckpointError("checkpoint wall contacts are not sorted");
    }
  }
  if (!(s.anchor_x.size() == s.anchor_y.size() && (s.anchor_x.empty() || s.anchor_x.size() == n)) ||
      !finite_all(s.anchor_x) || !finite_all(s.anchor_y))
    throw CheckpointError("checkpoint neighbour anchors are inconsistent");
  for (double v : {s.time, s.bucket.x, s.bucket.y, s.bucket.angle, s.bucket_prev.x, s.bucket_prev.y,
                   s.bucket_prev.angle})
    if (!std::isfinite(v)) throw CheckpointError("checkpoint holds a non-finite time or bucket pose");
  check_ranges(model, s);
  return s;
}

void save_checkpoint(const std::string& path, const Model& model, const State& state) {
  // A name in a shared folder may belong to someone else's file: only a
  // checkpoint is replaced.
  if (path_kind(path) == PathKind::kRegular) {
    char head[sizeof kMagic] = {};
    const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
    const bool ours = fd >= 0 && ::read(fd, head, sizeof head) == ssize_t(sizeof head) &&
                      std::memcmp(head, kMagic, sizeof head) == 0;
    if (fd >= 0) ::close(fd);
    if (!ours)
      throw FileError(FileError::Kind::kUnwritable,
                      "'" + path + "' exists and is not a loader_dem checkpoint; not replaced");
  }
  AtomicFile file(path);
  write_checkpoint(file.out(), model, state);
  if (!file.out()) throw CheckpointError("checkpoint write failed");
  file.commit();
}

State load_checkpoint(const std::string& path, const Model& model, std::size_t max_bytes) {
  std::istringstream in(read_regular_file(path, max_bytes));
  return read_checkpoint(in, model);
}

}  // namespace loader_dem
