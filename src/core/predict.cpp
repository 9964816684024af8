// Batch prediction (predict.h): a worker set over Session copies.
#include "loader_dem/predict.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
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

// One candidate on its fork, which `fork` prepared.
void run(Session& s, const PredictOptions& o, CandidateResult& r) {
  const double end = s.plan().end_time() + o.extra_time;
  r.start_time = s.time();
  const auto t0 = Clock::now();
  const double c0 = thread_cpu_seconds();
  s.advance(end, 0.0, &r.samples);
  r.cpu_seconds = thread_cpu_seconds() - c0;
  r.wall_seconds = seconds_since(t0);
  r.sim_seconds = s.time() - r.start_time;
  r.guard = s.guard_status();
  r.guard_ok = !s.diverged();
  r.metrics = s.metrics();
  r.final_hash = s.state().hash();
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
  else if (start.diverged())
    os << "the start session was stopped by the guard";
  return os.str();
}

}  // namespace

BatchResult predict_batch(const Session& start, const std::vector<Candidate>& candidates,
                          const PredictOptions& options) {
  BatchResult out;
  out.error = check_options(start, options);
  if (!out.error.empty()) return out;
  const std::size_t n = candidates.size();
  out.candidates.resize(n);
  // Every candidate is validated, and the batch sized, before any steps:
  // the forks are made once, here, and the workers only step them.
  std::vector<Session> forks(n);
  std::vector<char> ok(n, 0);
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
    ok[k] = 1;
    total += forks[k].plan().end_time() + options.extra_time - start.time();
  }
  if (total > options.max_total_seconds) {
    std::ostringstream os;
    os << "the batch simulates " << total << " s in all, more than max_total_seconds "
       << options.max_total_seconds << " s";
    out.error = os.str();
    for (auto& r : out.candidates) r.error = r.error.empty() ? out.error : r.error;
    return out;
  }
  out.threads = int(std::min<std::size_t>(std::size_t(options.threads), std::max<std::size_t>(n, 1)));
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t k; (k = next.fetch_add(1)) < n;) {
      if (!ok[k]) continue;
      CandidateResult& r = out.candidates[k];
      try {
        run(forks[k], options, r);
      } catch (const std::exception& e) {
        r.error = "candidate " + std::to_string(k) + " (" + r.id + "): failed: " + e.what();
        r.guard_ok = false;
      }
      forks[k] = Session();  // frees its state while the others run
    }
  };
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
  for (const auto& r : out.candidates) {
    out.sim_seconds_total += r.sim_seconds;
    out.cpu_seconds += r.cpu_seconds;
  }
  out.candidate_seconds_per_wall_second = out.wall_seconds > 0 ? out.sim_seconds_total / out.wall_seconds : 0.0;
  return out;
}

}  // namespace loader_dem
