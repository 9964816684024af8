// Numerical guards around step(): blow-up detection, recovery from an
// in-memory checkpoint, removal of escaped discs, and a bucket that never
// teleports. GuardedStepper wraps step() with all of them; the CLI, the node
// and the predictor step through it, so nobody is handed a bad value. The
// time-step limit is in timestep.h, the energies it budgets in energy.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "loader_dem/model.h"
#include "loader_dem/staged.h"
#include "loader_dem/state.h"
#include "loader_dem/step.h"
#include "loader_dem/trajectory.h"

namespace loader_dem {

enum class GuardPolicy {
  kRecover,  // return to the last good checkpoint and retry with a smaller dt
  kStop,     // stop with an error state
};

struct GuardParams {
  GuardPolicy policy = GuardPolicy::kRecover;
  double max_overlap_ratio = 0.2;   // overlap / radius beyond this is a blow-up [-]
  double energy_slack = 1e-3;       // allowed kinetic energy excess over the budget [J]
  double check_interval = 1e-3;     // energy budget and checkpoint interval [s]
  // The budget's baseline is kept this long, so energy creeping up a little
  // at every check (an instability growing slowly) adds up against one slack
  // instead of getting a fresh slack every check_interval [s].
  double budget_window = 0.05;
  double retry_factor = 0.5;        // dt (and bucket speed limit) multiplier while recovering [-]
  double retry_time = 0.02;         // how long the smaller dt is kept [s]
  int max_retries = 4;              // consecutive recoveries before stopping [-]
  double max_bucket_speed = 2.0;    // the bucket never moves faster [m/s]
  double max_bucket_rate = 10.0;    // nor turns faster [rad/s]
};

struct GuardStatus {
  bool failed = false;           // stopped: the state is the last good one
  std::string message;           // why, when failed or after a recovery
  int64_t recoveries = 0;        // rollbacks so far
  int64_t removed = 0;           // discs removed for leaving the domain
  int64_t bucket_limited = 0;    // steps where the bucket command was speed-limited
  double dt = 0;                 // dt in use now [s]
};

// One step as the guard releases it: what a caller needs of a step without
// its full state (for that, see on_stage below).
struct StepRecord {
  double time = 0;     // sim time at the end of the step [s]
  double dt = 0;       // the step's length (smaller while recovering) [s]
  int64_t step = 0;    // State::step after it [-]
  BucketPose bucket;   // bucket tip pose after it [m], [rad]
  int particles = 0;   // discs in the state after it [-]
  StepReport report;   // force on the bucket, contacts, overlap
};

// What advance() does with the steps after the last scheduled check when it
// reaches t_end.
enum class Release {
  kValidated,  // check them at once, so every step up to state.time is released
  kAtChecks,   // keep them pending: the next call's first check releases them
};

// Steps a state with every guard on. Holds the model it steps with (dt may
// shrink while recovering) and its own Stepper.
//
// Which steps a caller sees. Every step must pass the per-step checks (a
// finite bucket force and finite positions, overlaps within
// max_overlap_ratio); the finite-state and energy-budget checks run at the
// first step at or after each check_interval. A step is pending until the
// next of those checks passes, and only then released to on_step; when a
// check fails, the state goes back to the last passed check and the pending
// steps are discarded, never released. So on_step sees exactly the accepted
// history: each step once, in time order, each one validated by a check at
// or after it, none from a pass that was rolled back. With policy kStop
// nothing after the last passed check is released.
//
// Callers that need more of a step than its StepRecord (a particle snapshot,
// the fastest disc) compute it from the state in on_stage(state, record),
// which sees every step that passed the per-step checks, as it is stepped,
// hold it (StagedValues, staged.h) and commit it when on_step releases that
// step's record. on_discard(t) says that everything staged after sim time t
// is void: the state went back to t (the last released step, or the state
// the stepper started from) and the steps after it are stepped again.
//
// With Release::kValidated (the default) advance() runs the check on its
// last step when steps are pending, so when it returns true every step up to
// state.time has been released and the state is a checked one; if that
// check fails, the interval is rolled back and stepped again before it
// returns. That is one extra check per call, at most: callers that advance
// in short chunks pass kAtChecks for all of them and finish with
// advance(state, state.time, ...), which only checks. The scheduled checks
// stay at the same sim times however a run is chunked (until a rollback,
// which restarts them from the state it returns to).
class GuardedStepper {
 public:
  GuardedStepper(const Model& model, const GuardParams& params = {});
  // Advances `state` until its time reaches t_end [s], the bucket following
  // `bucket_at(t)` within the speed limits; on_step(const StepRecord&),
  // on_stage(const State&, const StepRecord&) and on_discard(double) as
  // described above. Returns false when the guard stopped the run
  // (status().failed; the state is the last checked one).
  template <class PoseFn, class EmitFn, class StageFn, class DiscardFn>
  bool advance(State& state, double t_end, PoseFn bucket_at, EmitFn on_step, StageFn on_stage,
               DiscardFn on_discard, Release release = Release::kValidated);
  template <class PoseFn, class EmitFn>
  bool advance(State& state, double t_end, PoseFn bucket_at, EmitFn on_step,
               Release release = Release::kValidated) {
    return advance(state, t_end, bucket_at, on_step, [](const State&, const StepRecord&) {}, [](double) {},
                   release);
  }
  bool advance(State& state, double t_end, const Trajectory& traj);
  const GuardStatus& status() const { return status_; }
  const Model& model() const { return model_; }
  const Stepper& stepper() const { return stepper_; }
  // Neighbour-list rebuilds over this stepper's life [-]: a rollback starts
  // the stepper afresh, whose own count restarts.
  int64_t rebuilds() const { return rebuilds_before_ + stepper_.rebuilds(); }
  // Steps stepped but not yet released (kAtChecks) [-].
  std::size_t pending() const { return pending_.size(); }
  // Forget the in-memory checkpoint and the pending steps (after the state
  // was replaced).
  void reset() {
    have_good_ = false;
    rebuilds_before_ += stepper_.rebuilds();
    stepper_.reset();
    pending_.clear();
  }

 private:
  enum class Outcome { kPending, kChecked, kRolledBack, kStopped };
  Outcome one_step(State& state, const BucketPose& target, StepRecord& rec);
  // The scheduled checks' tests on `state` now; kChecked makes it the
  // rollback point, otherwise it rolls back.
  Outcome check(State& state, bool renew_baseline);
  Outcome roll_back(State& state, const std::string& why);
  bool check_budget(const State& state, bool renew_baseline, std::string* why);
  bool remove_escaped(State& state);  // false on a non-finite position
  BucketPose limit_bucket(const State& state, const BucketPose& target);

  Model base_, model_;
  GuardParams params_;
  GuardStatus status_;
  Stepper stepper_;
  int64_t rebuilds_before_ = 0;  // rebuilds of the stepper before its last reset
  State good_;                 // last state that passed the checks
  int64_t good_removed_ = 0, good_limited_ = 0;  // status counts at good_
  bool have_good_ = false;
  double next_check_ = 0;      // sim time of the next scheduled check [s]
  double retry_until_ = -1;    // sim time until which dt stays reduced [s]
  int consecutive_ = 0;
  std::vector<StepRecord> pending_;  // stepped since good_, not yet released
  // Energy budget since the baseline: total energy must not grow by more
  // than the work the bucket did (plus the slack).
  double budget_energy_ = 0;   // kinetic + potential + spring at the baseline [J]
  double bucket_work_ = 0;     // work done by the bucket since then [J]
  double budget_until_ = 0;    // sim time the baseline is renewed [s]
  void reset_budget(const State& state);
};

template <class PoseFn, class EmitFn, class StageFn, class DiscardFn>
bool GuardedStepper::advance(State& state, double t_end, PoseFn bucket_at, EmitFn on_step, StageFn on_stage,
                             DiscardFn on_discard, Release release) {
  if (status_.failed) return false;
  auto emit = [&] {
    for (const StepRecord& r : pending_) on_step(r);
    pending_.clear();
  };
  for (;;) {
    while (state.time + 0.5 * model_.dt < t_end) {
      StepRecord rec;
      const Outcome o = one_step(state, bucket_at(state.time + model_.dt), rec);
      if (o == Outcome::kRolledBack || o == Outcome::kStopped) {
        pending_.clear();
        on_discard(state.time);
        if (o == Outcome::kStopped) return false;
        continue;  // step again from the good state
      }
      on_stage(static_cast<const State&>(state), static_cast<const StepRecord&>(rec));
      pending_.push_back(rec);
      if (o == Outcome::kChecked) emit();
    }
    if (release == Release::kAtChecks || pending_.empty()) return true;
    // The last partial interval: check it now instead of at the next
    // scheduled check.
    const Outcome o = check(state, false);
    if (o == Outcome::kChecked) {
      emit();
      return true;
    }
    pending_.clear();
    on_discard(state.time);
    if (o == Outcome::kStopped) return false;
    // Rolled back: step the interval again (the loop above), then check.
  }
}

}  // namespace loader_dem
