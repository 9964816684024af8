// Batch prediction: K candidate bucket motions, each run on its own copy of
// one start Session (the live node's, a loaded checkpoint's, a scene's
// settled pile: the pile is built and settled once, then forked K times).
// Each candidate is validated like a command (Session::command,
// merge_command) and a bad one gets its reason by index while the others
// run. Candidates run on a small set of worker threads that take them by an
// atomic index; each works on its own Session copy and nothing shared is
// written, so a candidate's result is bit for bit the one it gets run alone
// from the same start (test_predict checks it). docs/planning.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "loader_dem/command.h"
#include "loader_dem/guard.h"
#include "loader_dem/metrics.h"
#include "loader_dem/sampler.h"
#include "loader_dem/session.h"

namespace loader_dem {

struct Candidate {
  std::string id;         // a name for the results (any text here; dem_predict wants plain names)
  BucketCommand command;  // waypoint times from the fork's time (start_now) or absolute
};

struct PredictOptions {
  double extra_time = 0.0;    // simulated past the end of each candidate's plan [s]
  double sample_period = 0.0; // between samples [s]; 0 = the start session's
  int threads = 1;            // worker threads, at most kMaxPredictThreads [-]
  CommandLimits limits;       // each candidate is checked against these
  // The whole batch is refused up front when its candidates' simulated time
  // (plan end - start + extra_time, summed) exceeds this [s].
  double max_total_seconds = 600.0;
};

constexpr int kMaxPredictThreads = 64;

struct CandidateResult {
  std::string id;
  std::string error;            // empty: it ran; else why it was refused (nothing ran)
  bool guard_ok = false;        // ran to its end without the guard stopping it
  GuardStatus guard;            // recoveries, removals, the stop message
  std::vector<Sample> samples;  // at the sample times from the fork on (slice forces, session.h)
  ScoopMetrics metrics;         // from the fork to its end (metrics.h), width-scaled
  double start_time = 0;        // sim time of the fork [s]
  double sim_seconds = 0;       // simulated [s]
  double wall_seconds = 0;      // wall time of this candidate [s]
  double cpu_seconds = 0;       // CPU time of its worker thread while it ran [s]
  uint64_t final_hash = 0;      // State::hash at its end
};

struct BatchResult {
  std::string error;            // non-empty: the whole batch was refused, nothing ran
  std::vector<CandidateResult> candidates;  // in the order given
  int threads = 1;              // worker threads used [-]
  double sim_seconds_total = 0; // simulated, summed over candidates [s]
  double wall_seconds = 0;      // wall time of the batch [s]
  double candidate_seconds_per_wall_second = 0;  // sim_seconds_total / wall_seconds [-]
  // The candidates' CPU time, summed [s]: on a machine shared with other
  // work, sim_seconds_total / cpu_seconds is what one core gives alone.
  double cpu_seconds = 0;
};

// Runs every candidate from `start` (which is only read). Never throws for
// a bad candidate or option: the reason is in the result.
BatchResult predict_batch(const Session& start, const std::vector<Candidate>& candidates,
                          const PredictOptions& options);

}  // namespace loader_dem
