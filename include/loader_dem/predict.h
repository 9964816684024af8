// Batch prediction: K candidate bucket motions, each run on its own copy of
// one start Session (the live node's, a loaded checkpoint's, a scene's
// settled pile: the pile is built and settled once, then forked K times).
// Each candidate is validated like a command (Session::command,
// merge_command) and a bad one gets its reason by index while the others
// run. Candidates whose plans begin with the same waypoints (bit for bit)
// share those steps: the shared prefix is stepped once, up to a step before
// the plans part, and each candidate goes on from an exact clone of its end
// (Session::clone). Nodes of that tree run on a small set of worker threads,
// each on its own Session, and nothing shared is written, so a candidate's
// result is bit for bit the one it gets run alone from the same start
// (test_predict checks it). With PredictOptions::share_tolerance > 0, plans
// that agree within it share too: a candidate then moves within the
// tolerance of its own plan, not exactly on it. docs/planning.md.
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
  // The same in steps (simulated time over the fork's dt), so a tiny dt
  // cannot turn an allowed time into hours of stepping [-].
  double max_total_steps = 1e8;
  // Step a prefix the candidates' plans share once (false: every candidate
  // from the fork on its own, the A/B of bench/batch_bench).
  bool share_prefixes = true;
  // 0: a prefix is shared while the plans' waypoints are equal bit for bit,
  // and each result is its run alone. > 0: while the plans' poses agree
  // within this in x, y [m] and angle [rad], stepped with one member's plan
  // (docs/planning.md), at most kMaxShareTolerance.
  double share_tolerance = 0.0;
};

constexpr double kMaxShareTolerance = 1e-3;  // [m], [rad]

constexpr int kMaxPredictThreads = 64;

// Candidates in one batch; more are refused before any is copied [-].
constexpr std::size_t kMaxPredictCandidates = 1024;
// Discs in all the candidates' copies of the start together (candidates x
// discs), held at once; more are refused before any is copied. A copy
// takes some 80 bytes per disc, so this is about 4 GB [-].
constexpr double kMaxPredictDiscCopies = 5e7;

struct CandidateResult {
  std::string id;
  std::string error;            // empty: it ran; else why it was refused (nothing ran)
  bool guard_ok = false;        // ran to its end without the guard stopping it
  GuardStatus guard;            // recoveries, removals, the stop message
  std::vector<Sample> samples;  // at the sample times from the fork on (slice forces, session.h)
  ScoopMetrics metrics;         // from the fork to its end (metrics.h), width-scaled
  double start_time = 0;        // sim time of the fork [s]
  double sim_seconds = 0;       // simulated [s]
  // Wall and worker CPU time of its steps [s]; a shared prefix's is split
  // evenly among the candidates that share it, so the sums are the batch's.
  double wall_seconds = 0;
  double cpu_seconds = 0;
  int64_t steps = 0;            // steps from the fork to its end, as if run alone [-]
  int64_t shared_steps = 0;     // of those, stepped once for it and other candidates [-]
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
  // Steps the batch took, each shared prefix once [-]; the candidates'
  // `steps` summed, less this, is the work sharing saved.
  int64_t steps_total = 0;
  int64_t steps_shared = 0;     // of steps_total, in prefixes shared by 2 or more candidates [-]
};

// Runs every candidate from `start` (which is only read). Never throws for
// a bad candidate or option: the reason is in the result.
BatchResult predict_batch(const Session& start, const std::vector<Candidate>& candidates,
                          const PredictOptions& options);

}  // namespace loader_dem
