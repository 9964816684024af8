// Numerical guards: the critical time step, blow-up detection, recovery from
// an in-memory checkpoint, removal of escaped discs, and a bucket that never
// teleports. GuardedStepper wraps step() with all of them; the CLI, the node
// and the predictor step through it, so nobody is handed a bad value.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <utility>
#include <vector>

#include "loader_dem/model.h"
#include "loader_dem/state.h"
#include "loader_dem/step.h"
#include "loader_dem/trajectory.h"

namespace loader_dem {

// Critical time step of the explicit scheme for this contact law.
//
// Linear analysis (O'Sullivan & Bray 2004, Engineering Computations 21:278,
// for the central-difference scheme in DEM): write the contact springs as a
// stiffness matrix K and the dashpots as a damping matrix C over the discs'
// degrees of freedom. Both are built from the same contact graph, so with
// one k and one eta, C = (eta / k) K, and every mode of angular frequency
// omega has the damping ratio zeta = eta omega / (2 k).
//  - omega_max^2 <= 2 Z k / m_min: Gershgorin's bound on M^-1 K for a disc
//    of the smallest mass held by Z contacts (Z = 6, a 2D hexagonal packing;
//    the critical step falls with the coordination number, as Otsubo,
//    O'Sullivan & Shire 2017, Computers and Geotechnics 86:67, measured).
//  - Semi-implicit Euler on x'' + 2 zeta omega x' + omega^2 x = 0 is stable
//    (Jury test on its 2x2 update matrix) for
//      dt < (2 / omega) (sqrt(1 + zeta^2) - zeta),
//    which falls as zeta grows, so the bound is taken at omega_max with the
//    zeta of that mode (zeta = eta omega_max / 2k, 0.42 for the paper's
//    material), not the zeta of one disc on one spring (0.12; with that the
//    guard's limit passed the measured edge from eta ~ 200 N s/m up).
//    Burns & Hanley 2017 (Int. J. Numer. Meth. Eng. 110:186) show the same
//    fall of the critical step with damping, and with rotation.
// For the paper scene this gives 2.5e-5 s; dem_stress measures the edge at
// 3.25-3.5e-5 s (docs/stability.md), and the guard allows half the bound.
// Tangential springs coupled with rotation are stiffer: in a hexagonal pack
// whose contacts stick, every disc turning the same way is an exact mode
// with omega_r^2 = 2 Z k_s r^2 / I = 2 Z k_s / (beta m), beta = I / m r^2.
// Coulomb friction caps those springs, so above their bound the pile does
// not blow up - the measured edge barely moves when k_s is quartered - but
// it "boils": discs jitter at ~1 cm/s and the mean bucket force is off by
// 13 % at 1.5e-5 s and by more than 100 % from 2.5e-5 s (docs/stability.md). That bound is `rotational`; the guard's limit is the
// smaller of it and half the normal bound (they coincide for the paper's
// material: 1.27e-5 and 1.25e-5 s). With no friction anywhere it is infinite.
// The contact period of the lightest pair, t_c = pi / sqrt(k/m* - (eta/2m*)^2),
// is reported too: the usual accuracy rule is dt <= t_c / N with N ~ 10-50.
// LIGGGHTS' fix check/timestep/gran applies the same idea as a warning: dt
// against a fraction of the Rayleigh and Hertz times. Here dt above `safe`
// is refused unless time.allow_unsafe_dt is set.
struct TimestepLimits {
  double critical = 0;      // stability limit of the normal (and tangential) springs [s]
  double rotational = 0;    // accuracy limit of the sticking tangential springs with rotation [s]
  double contact_time = 0;  // t_c of the lightest pair [s]
  double safe = 0;          // what the guard allows: min(kSafeFraction x critical, rotational) [s]
  double min_mass = 0;      // [kg]
};
constexpr int kCoordinationBound = 6;
constexpr double kSafeFraction = 0.5;
constexpr double kAutoDtDivisor = 10.0;  // time.dt: auto = t_c / 10 (capped at the safe limit)
TimestepLimits timestep_limits(const Model& model, double min_radius);
// Empty when dt is safe, else a message saying why and how to override.
std::string check_timestep(const Model& model, double min_radius);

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
// shrink while recovering) and its own scratch.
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
// hold it (StagedValues below) and commit it when on_step releases that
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
  Scratch& scratch() { return scratch_; }
  // Neighbour-list rebuilds over this stepper's life [-]: a rollback starts
  // a fresh scratch, whose own count restarts.
  int64_t rebuilds() const { return rebuilds_before_ + scratch_.rebuilds; }
  // Steps stepped but not yet released (kAtChecks) [-].
  std::size_t pending() const { return pending_.size(); }
  // Forget the in-memory checkpoint and the pending steps (after the state
  // was replaced).
  void reset() {
    have_good_ = false;
    rebuilds_before_ += scratch_.rebuilds;
    scratch_ = Scratch{};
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
  Scratch scratch_;
  int64_t rebuilds_before_ = 0;  // rebuilds of the scratches before this one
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

// Values computed from the full state of a pending step, held until the
// guard releases that step or discards it: stage() from on_stage, release()
// from on_step, discard_after() from on_discard.
template <class T>
class StagedValues {
 public:
  void stage(double time, T value) { items_.emplace_back(time, std::move(value)); }
  // Hands every value staged at or before `time` to take(time, value), oldest first.
  template <class F>
  void release(double time, F take) {
    while (!items_.empty() && items_.front().first <= time) {
      take(items_.front().first, items_.front().second);
      items_.pop_front();
    }
  }
  // Drops every value staged after `time`.
  void discard_after(double time) {
    while (!items_.empty() && items_.back().first > time) items_.pop_back();
  }
  bool empty() const { return items_.empty(); }
  std::size_t size() const { return items_.size(); }

 private:
  std::deque<std::pair<double, T>> items_;
};

// Jammed starts. A disc list written with overlaps (a lattice packed too
// tight, positions from another code) stores 1/2 k_n delta^2 per contact: at
// 20 % of a diameter that is ~1.4 J against a 2 g disc, which released at once
// leaves at tens of m/s and blows the run up. relax_overlaps() pushes the
// discs apart first, quasi-statically: the normal contact law only (friction
// and gravity off, no bucket), each disc's speed capped at max_speed so no
// disc moves more than max_speed * dt per step (the idea of LAMMPS
// fix nve/limit), and a disc's velocity zeroed whenever it points against its
// force (per-disc "quick-min" quench), so the stored energy is bled off
// instead of turned into motion. It stops once the largest overlap is below
// target_overlap_ratio of the smaller radius. Only positions change: the
// velocities, time, step and contact histories are restored or cleared.
struct RelaxParams {
  double trigger_overlap_ratio = 0.02;  // relax only if some overlap / radius exceeds this [-]
  double target_overlap_ratio = 1e-3;   // stop once every overlap / radius is below this [-]
  double max_speed = 0.05;              // speed cap while relaxing [m/s]
  double max_time = 2.0;                // give up after this much relaxation time [s]
};
struct RelaxReport {
  bool relaxed = false;          // the start was jammed and relaxation ran
  bool converged = false;        // it ended below the target (or nothing was needed)
  double initial_overlap = 0;    // largest overlap / radius before [-]
  double final_overlap = 0;      // and after [-]
  int64_t steps = 0;             // relaxation steps [-]
  double max_displacement = 0;   // farthest a disc was moved [m]
};
RelaxReport relax_overlaps(const Model& model, State& state, const RelaxParams& params = {});
// Largest overlap / radius (smaller radius for a pair) over the touching
// particle and static-wall contacts of `state`, found through the neighbour grid.
double max_overlap_ratio(const Model& model, const State& state);

double potential_energy(const Model& model, const State& state);
// Spring energy of the touching contacts, particle and wall [J].
double elastic_energy(const Model& model, const State& state);
// Kinetic + potential + elastic [J]: never grows by more than the bucket's work.
double total_energy(const Model& model, const State& state);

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
