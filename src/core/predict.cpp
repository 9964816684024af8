// Batch prediction (predict.h): candidates whose plans share their first
// waypoints (or agree within a tolerance) form a tree; each node's span is
// stepped once, by a worker pool that takes the largest ready subtree
// first, and cloned for its children.
#include "loader_dem/predict.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <exception>
#include <mutex>
#include <sstream>
#include <thread>

#include <time.h>

namespace loader_dem {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// CPU time of the calling thread [s].
double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Checks a candidate and merges it into a copy of `start`; empty when it
// may run, else why not (then *out is not to be used).
std::string fork(const Session& start, const Candidate& c, const PredictOptions& o, Session* out) {
  *out = start;
  const std::string why = out->command(c.command, o.limits);
  if (!why.empty()) return why;
  if (o.sample_period > 0) {
    try {
      out->set_sample_period(o.sample_period);
    } catch (const std::exception& e) {
      return std::string("sample_period: ") + e.what();
    }
  }
  out->reset_metrics();
  return {};
}

std::string check_options(const Session& start, const PredictOptions& o) {
  std::ostringstream os;
  if (!(o.threads >= 1 && o.threads <= kMaxPredictThreads))
    os << "threads must be 1 to " << kMaxPredictThreads << ", got " << o.threads;
  else if (!std::isfinite(o.extra_time) || o.extra_time < 0)
    os << "extra_time must be finite and >= 0";
  else if (!std::isfinite(o.sample_period) || o.sample_period < 0)
    os << "sample_period must be finite and >= 0 (0 = the session's)";
  else if (!(o.max_total_seconds >= 0))
    os << "max_total_seconds must be >= 0";
  else if (!(o.max_total_steps >= 0))
    os << "max_total_steps must be >= 0";
  else if (!(o.share_tolerance >= 0 && o.share_tolerance <= kMaxShareTolerance))
    os << "share_tolerance must be finite, >= 0 and at most " << kMaxShareTolerance << " (m, rad), got "
       << o.share_tolerance;
  else if (start.diverged())
    os << "the start session was stopped by the guard";
  return os.str();
}

// Bitwise, so a shared prefix is one the candidates step identically.
bool same_waypoint(const Waypoint& a, const Waypoint& b) {
  const double x[4] = {a.t, a.pose.x, a.pose.y, a.pose.angle}, y[4] = {b.t, b.pose.x, b.pose.y, b.pose.angle};
  return std::memcmp(x, y, sizeof x) == 0;
}

bool within(const BucketPose& a, const BucketPose& b, double tol) {
  return std::abs(a.x - b.x) <= tol && std::abs(a.y - b.y) <= tol && std::abs(a.angle - b.angle) <= tol;
}

// The last time >= from up to which plans a and b agree within tol: -inf
// when they differ at from, +inf when everywhere after it. Their difference
// is linear between the union of their waypoint times (and constant past
// both ends), so its extremes on [from, t] are at from and those times.
// Once past `limit` it returns a time past it, not the last: the callers
// only ask whether the answer is past a time, and the tree is built in
// time proportional to the waypoints each span holds.
double agree_until(const Trajectory& a, const Trajectory& b, double from, double tol, double limit) {
  if (!within(a.pose_at(from), b.pose_at(from), tol)) return -INFINITY;
  const auto &p = a.points(), &q = b.points();
  const auto after = [from](const std::vector<Waypoint>& w) {
    return std::size_t(std::upper_bound(w.begin(), w.end(), from,
                                         [](double v, const Waypoint& x) { return v < x.t; }) -
                       w.begin());
  };
  std::size_t i = after(p), j = after(q);
  double last = from;
  for (;;) {
    if (last > limit) return last;
    while (i < p.size() && !(p[i].t > last)) ++i;
    while (j < q.size() && !(q[j].t > last)) ++j;
    if (i == p.size() && j == q.size()) return INFINITY;
    const double t = i == p.size() ? q[j].t : j == q.size() ? p[i].t : std::min(p[i].t, q[j].t);
    if (!within(a.pose_at(t), b.pose_at(t), tol)) return last;
    last = t;
  }
}

// One span of simulated time stepped once for its members: a shared prefix
// (up to just before their plans part) or a leaf (to the members' end; more
// than one member only when their plans are the same, or agree within the
// tolerance to one end).
struct Node {
  int parent = -1;
  std::vector<int> children;
  std::vector<std::size_t> members;  // candidate indices
  bool leaf = false;
  double to = 0;         // sim time it steps to [s]
  double work = 0;       // simulated seconds of this node and all below it [s]
  Session session;       // its start, then its end (cloned for the children)
  std::vector<Sample> samples;
  int64_t steps = 0;
  double wall = 0, cpu = 0;  // [s]
  std::string error;
  // A leaf's end.
  GuardStatus guard;
  bool guard_ok = false;
  ScoopMetrics metrics;
  double end_time = 0;   // [s]
  uint64_t hash = 0;
};

// Builds the tree of shared prefixes over the candidates in `set`, which
// all have the same waypoints [0, level). Appends nodes; `parent` is the
// node whose end they start from (-1: the fork), `from` its end time [s].
class TreeBuilder {
 public:
  TreeBuilder(const std::vector<Trajectory>& plans, const std::vector<double>& ends, double dt, double tol,
              std::vector<Node>& nodes)
      : plans_(plans), ends_(ends), dt_(dt), tol_(tol), nodes_(nodes) {}

  void leaf(std::vector<std::size_t> set, int parent) {
    Node n;
    n.leaf = true;
    n.to = ends_[set[0]];
    n.members = std::move(set);
    add(std::move(n), parent);
  }

  void build(std::vector<std::size_t> set, std::size_t level, double from, int parent) {
    for (;;) {
      if (set.size() == 1) return leaf(std::move(set), parent);
      const auto& first = plans_[set[0]].points();
      bool all_end = true, all_same = first.size() > level;
      for (std::size_t k : set) {
        const auto& p = plans_[k].points();
        all_end = all_end && p.size() == level;
        all_same = all_same && p.size() > level && same_waypoint(p[level], first[level]);
      }
      if (all_end) return leaf(std::move(set), parent);  // the same plan
      if (!all_same) break;
      ++level;
    }
    // The plans part after waypoint level - 1: they move alike until its
    // time, and the steps that end a step before it see the same poses.
    const double until = level > 0 ? plans_[set[0]].points()[level - 1].t - dt_ : -INFINITY;
    const int base = shared_span(set, until, &from, parent);
    // Classes by waypoint `level` (none: the plan ended; those are one plan).
    auto classes = classes_of(set, [&](std::size_t lead, std::size_t k) {
      const auto& p = plans_[k].points();
      const auto& q = plans_[lead].points();
      return p.size() == level ? q.size() == level : q.size() > level && same_waypoint(p[level], q[level]);
    });
    for (auto& c : classes) build(std::move(c), level, from, base);
  }

  // The tree of spans whose members' plans agree within the tolerance with
  // their first member's (the leader's, which steps the span) from `from`.
  // A span ends a step before the first time some member stops agreeing
  // (as build's before its parting waypoint); the members then go on in
  // classes that agree with their own leader past that time.
  void build_within(std::vector<std::size_t> set, double from, int parent) {
    if (set.size() == 1) return leaf(std::move(set), parent);
    double split = INFINITY;
    for (std::size_t k = 1; k < set.size(); ++k) split = std::min(split, agreement(set[0], set[k], from, split));
    if (split == INFINITY) return leaf(std::move(set), parent);  // one motion to one end
    const double until = split - dt_;
    const int base = shared_span(set, until, &from, parent);
    // Each class's leader agrees with the set's past `split` with none of
    // the members that stopped there, so every class is smaller than `set`.
    auto classes =
        classes_of(set, [&](std::size_t lead, std::size_t k) { return agreement(lead, k, from, split) > split; });
    for (auto& c : classes) build_within(std::move(c), from, base);
  }

 private:
  // A node stepping `set` from *from to `until` under `parent`, when that is
  // at least a step; moves *from to its end. Returns the children's parent.
  int shared_span(const std::vector<std::size_t>& set, double until, double* from, int parent) {
    if (!(until >= *from + dt_)) return parent;
    Node n;
    n.to = until;
    n.members = set;
    *from = until;
    return add(std::move(n), parent);
  }
  // `set` split into classes in order: each member joins the first class
  // whose first member `same(lead, k)` accepts, else starts one.
  template <class Same>
  static std::vector<std::vector<std::size_t>> classes_of(const std::vector<std::size_t>& set, Same same) {
    std::vector<std::vector<std::size_t>> classes;
    for (std::size_t k : set) {
      auto it = std::find_if(classes.begin(), classes.end(),
                             [&](const std::vector<std::size_t>& c) { return same(c[0], k); });
      if (it == classes.end()) classes.push_back({k});
      else it->push_back(k);
    }
    return classes;
  }
  int add(Node n, int parent) {
    n.parent = parent;
    nodes_.push_back(std::move(n));
    const int id = int(nodes_.size()) - 1;
    if (parent >= 0) nodes_[parent].children.push_back(id);
    return id;
  }
  // agree_until, and no later than the earlier end when the ends differ.
  double agreement(std::size_t a, std::size_t b, double from, double limit) const {
    const double t = agree_until(plans_[a], plans_[b], from, tol_, limit);
    return ends_[a] == ends_[b] ? t : std::min({t, ends_[a], ends_[b]});
  }
  const std::vector<Trajectory>& plans_;
  const std::vector<double>& ends_;
  double dt_, tol_;
  std::vector<Node>& nodes_;
};

// Steps node n from its session to its end.
void run_node(Node& n, const Trajectory& plan) {
  n.session.set_plan(plan);
  const int64_t s0 = n.session.steps();
  const auto t0 = Clock::now();
  const double c0 = thread_cpu_seconds();
  n.session.advance(n.to, 0.0, &n.samples, n.leaf ? Release::kValidated : Release::kAtChecks);
  n.cpu = thread_cpu_seconds() - c0;
  n.wall = seconds_since(t0);
  n.steps = n.session.steps() - s0;
  if (!n.leaf) return;
  const Session& s = n.session;
  n.guard = s.guard_status();
  n.guard_ok = !s.diverged();
  n.metrics = s.metrics();
  n.end_time = s.time();
  n.hash = s.state().hash();
  n.session = Session();  // frees its state while the others run
}

}  // namespace

BatchResult predict_batch(const Session& start, const std::vector<Candidate>& candidates,
                          const PredictOptions& options) {
  BatchResult out;
  out.error = check_options(start, options);
  if (!out.error.empty()) return out;
  const std::size_t n = candidates.size();
  if (n > kMaxPredictCandidates) {
    out.error = "the batch has " + std::to_string(n) + " candidates, more than " +
                std::to_string(kMaxPredictCandidates);
    return out;
  }
  const double copies = double(n) * double(start.state().size());
  if (copies > kMaxPredictDiscCopies) {
    std::ostringstream os;
    os << "the batch would copy the start's " << start.state().size() << " discs for each of its " << n
       << " candidates, " << copies << " discs held at once, more than " << kMaxPredictDiscCopies
       << ": fewer candidates per batch";
    out.error = os.str();
    return out;
  }
  out.candidates.resize(n);
  // Every candidate is validated, and the batch sized, before any steps.
  std::vector<Session> forks(n);
  std::vector<Trajectory> plans(n);
  std::vector<double> ends(n, 0.0);
  std::vector<std::size_t> accepted;
  double total = 0;
  for (std::size_t k = 0; k < n; ++k) {
    CandidateResult& r = out.candidates[k];
    r.id = candidates[k].id;
    r.start_time = start.time();
    r.error = fork(start, candidates[k], options, &forks[k]);
    if (!r.error.empty()) {
      r.error = "candidate " + std::to_string(k) + " (" + r.id + "): " + r.error;
      forks[k] = Session();
      continue;
    }
    plans[k] = forks[k].plan();
    ends[k] = plans[k].end_time() + options.extra_time;
    accepted.push_back(k);
    total += ends[k] - start.time();
  }
  const double total_steps = total / start.model().dt;
  if (total > options.max_total_seconds || total_steps > options.max_total_steps) {
    std::ostringstream os;
    os << "the batch simulates " << total << " s in all";
    if (total > options.max_total_seconds)
      os << ", more than max_total_seconds " << options.max_total_seconds << " s";
    else
      os << ", " << total_steps << " steps of dt " << start.model().dt << " s, more than max_total_steps "
         << options.max_total_steps;
    out.error = os.str();
    for (auto& r : out.candidates) r.error = r.error.empty() ? out.error : r.error;
    return out;
  }

  std::vector<Node> nodes;
  nodes.reserve(2 * accepted.size());
  TreeBuilder tree(plans, ends, start.model().dt, options.share_tolerance, nodes);
  if (options.share_prefixes && !accepted.empty() && options.share_tolerance > 0) {
    tree.build_within(accepted, start.time(), -1);
  } else if (options.share_prefixes && !accepted.empty()) {
    tree.build(accepted, 0, start.time(), -1);
  } else {
    for (std::size_t k : accepted) tree.leaf({k}, -1);
  }
  // Work below each node (children come after their parent).
  std::vector<double> from(nodes.size(), start.time());
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].parent >= 0) from[i] = nodes[nodes[i].parent].to;
  for (std::size_t i = nodes.size(); i-- > 0;) {
    nodes[i].work += nodes[i].to - from[i];
    if (nodes[i].parent >= 0) nodes[nodes[i].parent].work += nodes[i].work;
  }
  std::vector<int> ready;
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].parent < 0) {
      nodes[i].session = std::move(forks[nodes[i].members[0]]);
      ready.push_back(int(i));
    }
  forks.clear();
  forks.shrink_to_fit();

  // Workers take the ready node with the most work below it; a finished
  // prefix hands a clone of its end to each child (its own state to the last).
  std::mutex m;
  std::condition_variable cv;
  std::size_t outstanding = ready.size();
  auto worker = [&] {
    std::unique_lock<std::mutex> lock(m);
    for (;;) {
      cv.wait(lock, [&] { return !ready.empty() || outstanding == 0; });
      if (ready.empty()) return;
      auto it = std::max_element(ready.begin(), ready.end(),
                                 [&](int a, int b) { return nodes[a].work < nodes[b].work; });
      Node& node = nodes[*it];
      ready.erase(it);
      lock.unlock();
      std::vector<int> next;
      try {
        run_node(node, plans[node.members[0]]);
        for (std::size_t c = 0; c < node.children.size(); ++c) {
          Node& child = nodes[node.children[c]];
          child.session = c + 1 < node.children.size() ? node.session.clone() : std::move(node.session);
          next.push_back(node.children[c]);
        }
      } catch (const std::exception& e) {
        node.error = std::string("failed: ") + e.what();
        next.clear();
      }
      node.session = Session();
      lock.lock();
      ready.insert(ready.end(), next.begin(), next.end());
      outstanding += next.size();
      --outstanding;
      cv.notify_all();
    }
  };
  out.threads = int(std::min<std::size_t>(std::size_t(options.threads), std::max<std::size_t>(n, 1)));
  const auto t0 = Clock::now();
  {
    std::vector<std::thread> pool;
    try {
      for (int w = 1; w < out.threads; ++w) pool.emplace_back(worker);
    } catch (const std::exception&) {
      // No more threads to be had: the ones started, and this one, do the rest.
    }
    out.threads = int(pool.size()) + 1;
    worker();
    for (auto& t : pool) t.join();
  }
  out.wall_seconds = seconds_since(t0);

  // Each candidate's result: its path from the fork to its leaf; a shared
  // node's cost is split evenly among the candidates that share it.
  std::vector<int> leaf_of(n, -1);
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].leaf)
      for (std::size_t k : nodes[i].members) leaf_of[k] = int(i);
  for (std::size_t k = 0; k < n; ++k) {
    if (leaf_of[k] < 0) continue;
    CandidateResult& r = out.candidates[k];
    std::vector<int> path;
    for (int i = leaf_of[k]; i >= 0; i = nodes[i].parent) path.push_back(i);
    std::reverse(path.begin(), path.end());
    bool ran = true;
    for (int i : path) {
      const Node& node = nodes[i];
      const double share = 1.0 / double(node.members.size());
      r.samples.insert(r.samples.end(), node.samples.begin(), node.samples.end());
      r.steps += node.steps;
      if (node.members.size() > 1) r.shared_steps += node.steps;
      r.wall_seconds += share * node.wall;
      r.cpu_seconds += share * node.cpu;
      if (!node.error.empty()) {
        r.error = "candidate " + std::to_string(k) + " (" + r.id + "): " + node.error;
        ran = false;
        break;
      }
    }
    if (!ran) continue;
    const Node& leaf = nodes[leaf_of[k]];
    r.guard = leaf.guard;
    r.guard_ok = leaf.guard_ok;
    r.metrics = leaf.metrics;
    r.final_hash = leaf.hash;
    r.sim_seconds = leaf.end_time - r.start_time;
  }
  for (const Node& node : nodes) {
    out.steps_total += node.steps;
    if (node.members.size() > 1) out.steps_shared += node.steps;
  }
  for (const auto& r : out.candidates) {
    out.sim_seconds_total += r.sim_seconds;
    out.cpu_seconds += r.cpu_seconds;
  }
  out.candidate_seconds_per_wall_second = out.wall_seconds > 0 ? out.sim_seconds_total / out.wall_seconds : 0.0;
  return out;
}

}  // namespace loader_dem
