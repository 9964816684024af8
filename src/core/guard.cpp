#include "loader_dem/guard.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string_view>
#include <vector>

#include "loader_dem/geometry.h"

namespace loader_dem {

TimestepLimits timestep_limits(const Model& model, double min_radius) {
  TimestepLimits t;
  const Material& m = model.material;
  t.min_mass = model.mass(min_radius);
  // The normal and the tangential law each bound the step; the smaller wins.
  auto bound = [&](double k, double eta) {
    const double w_max = std::sqrt(2.0 * kCoordinationBound * k / t.min_mass);
    // C = (eta / k) K: the stiffest mode is also the most damped one.
    const double zeta = eta * w_max / (2.0 * k);
    // (2 / w)(sqrt(1 + z^2) - z), written without the cancellation at large z.
    return 2.0 / w_max / (std::sqrt(1.0 + zeta * zeta) + zeta);
  };
  t.critical = std::min(bound(m.k_n, m.eta_n), bound(m.k_s, m.eta_s));
  // Every disc turning the same way against sticking tangential springs:
  // omega_r^2 = 2 Z k_s r^2 / I. Only friction makes the springs stick.
  const double mu = std::max({m.friction_particle, m.friction_bucket, m.friction_wall});
  t.rotational = mu > 0 ? bound(m.k_s / model.inertia_factor(), m.eta_s / model.inertia_factor()) : INFINITY;
  const double ms = 0.5 * t.min_mass;
  const double g = m.eta_n / (2.0 * ms);
  const double w2 = m.k_n / ms - g * g;
  t.contact_time = w2 > 0 ? M_PI / std::sqrt(w2) : INFINITY;
  t.safe = std::min(kSafeFraction * t.critical, t.rotational);
  return t;
}

std::string check_timestep(const Model& model, double min_radius) {
  const TimestepLimits t = timestep_limits(model, min_radius);
  if (model.dt <= t.safe) return "";
  std::ostringstream os;
  os << "time step " << model.dt << " s exceeds the safe limit " << t.safe << " s (the smaller of " << kSafeFraction
     << " x critical " << t.critical << " s and the rotational limit " << t.rotational << " s, for k "
     << std::max(model.material.k_n, model.material.k_s) << " N/m, smallest disc mass " << t.min_mass
     << " kg, coordination " << kCoordinationBound << "; contact time " << t.contact_time
     << " s); set time.allow_unsafe_dt: true to override";
  return os.str();
}

double potential_energy(const Model& model, const State& s) {
  double e = 0;
  for (int i = 0; i < s.size(); ++i)
    e -= (model.gravity.x() * s.x[i] + model.gravity.y() * s.y[i]) / s.inv_mass[i];
  return e;
}

GuardedStepper::GuardedStepper(const Model& model, const GuardParams& params)
    : base_(model), model_(model), params_(params) {
  status_.dt = model_.dt;
}

BucketPose GuardedStepper::limit_bucket(const State& s, const BucketPose& target) {
  // At most max speed times dt per step: a jump becomes a fast, finite move.
  // While recovering, the limits shrink with dt: a blow-up the bucket drove
  // (ploughing into a packed pile faster than the discs can give way) is
  // retried with a slower bucket, not only a smaller step.
  const double dt = model_.dt, slow = model_.dt / base_.dt;
  const double dx = target.x - s.bucket.x, dy = target.y - s.bucket.y;
  const double da = target.angle - s.bucket.angle;
  const double dist = std::hypot(dx, dy), lim = params_.max_bucket_speed * slow * dt;
  const double alim = params_.max_bucket_rate * slow * dt;
  if (dist <= lim && std::abs(da) <= alim) return target;
  ++status_.bucket_limited;
  const double u = dist > lim ? lim / dist : 1.0;
  BucketPose out{s.bucket.x + u * dx, s.bucket.y + u * dy, s.bucket.angle};
  out.angle += std::clamp(da, -alim, alim);
  return out;
}

bool GuardedStepper::remove_escaped(State& s) {
  // Only discs integrated this step can have moved out.
  const Domain& d = model_.domain;
  std::vector<int32_t> out;
  for (int i : scratch_.awake) {
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) return false;  // a blow-up, not an escape
    if (!(s.x[i] >= d.x_min && s.x[i] <= d.x_max && s.y[i] >= d.y_min && s.y[i] <= d.y_max)) out.push_back(i);
  }
  if (!out.empty()) {
    std::sort(out.rbegin(), out.rend());
    for (int i : out) s.remove_particle(i);
    status_.removed += int64_t(out.size());
    scratch_.lists_valid = scratch_.grid_valid = false;
    scratch_.fx.clear();  // sizes changed
    reset_budget(s);
  }
  return true;
}

double elastic_energy(const Model& model, const State& s) {
  // Normal and tangential springs of the touching pairs and wall contacts.
  const Material& m = model.material;
  double e = 0;
  for (const PairContact& c : s.pairs) {
    const double dx = s.x[c.i] - s.x[c.j], dy = s.y[c.i] - s.y[c.j];
    const double overlap = s.radius[c.i] + s.radius[c.j] - std::sqrt(dx * dx + dy * dy);
    if (overlap > 0) e += 0.5 * m.k_n * overlap * overlap + 0.5 * m.k_s * c.spring_t * c.spring_t;
  }
  // Wall contacts: overlap with the owned contact point of their segment.
  std::vector<const std::vector<Vec2>*> seg_pts;
  std::vector<int> seg_local;
  for (const auto& w : model.walls)
    for (int k = 0; k < w.segments(); ++k) { seg_pts.push_back(&w.points); seg_local.push_back(k); }
  const std::vector<Vec2> bw = bucket_world(model.bucket, s.bucket);
  for (const auto* v : {&s.wall_pairs, &s.bucket_contacts})
    for (const WallContact& c : *v) {
      const bool static_wall = c.segment < int(seg_pts.size());
      const std::vector<Vec2>& pts = static_wall ? *seg_pts[c.segment] : bw;
      const int k = static_wall ? seg_local[c.segment] : c.segment - int(seg_pts.size());
      if (k < 0 || k + 1 >= int(pts.size())) continue;
      Vec2 p;
      const Vec2 ctr(s.x[c.i], s.y[c.i]);
      if (!owned_contact_point(pts, k, ctr, &p)) continue;
      const double overlap = s.radius[c.i] - (ctr - p).norm();
      if (overlap > 0) e += 0.5 * m.k_n * overlap * overlap + 0.5 * m.k_s * c.spring_t * c.spring_t;
    }
  return e;
}

double total_energy(const Model& model, const State& s) {
  return kinetic_energy(s) + potential_energy(model, s) + elastic_energy(model, s);
}

bool GuardedStepper::check_budget(const State& s, bool renew_baseline, std::string* why) {
  const double e = total_energy(model_, s);
  const double allowed = budget_energy_ + bucket_work_ + params_.energy_slack;
  if (e > allowed) {
    std::ostringstream os;
    os << "energy rose to " << e << " J, above the budget " << allowed
       << " J (energy at the baseline + bucket work since + slack)";
    *why = os.str();
    return false;
  }
  if (renew_baseline && s.time >= budget_until_) {
    budget_energy_ = e;
    bucket_work_ = 0;
    budget_until_ = s.time + params_.budget_window;
  }
  return true;
}

void GuardedStepper::reset_budget(const State& s) {
  budget_energy_ = total_energy(model_, s);
  bucket_work_ = 0;
  budget_until_ = s.time + params_.budget_window;
}

namespace {
bool particles_finite(const State& s) {
  for (int i = 0; i < s.size(); ++i)
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || !std::isfinite(s.vx[i]) || !std::isfinite(s.vy[i]) ||
        !std::isfinite(s.omega[i]))
      return false;
  return true;
}
}  // namespace

GuardedStepper::Outcome GuardedStepper::one_step(State& s, const BucketPose& target, StepRecord& rec) {
  if (!have_good_) {
    // The first state becomes the rollback point, so it must be sane itself.
    if (!particles_finite(s)) {
      status_.failed = true;
      status_.message = "stopped at t = " + std::to_string(s.time) + " s: the initial state holds non-finite values";
      return Outcome::kStopped;
    }
    good_ = s;
    good_removed_ = status_.removed;
    good_limited_ = status_.bucket_limited;
    have_good_ = true;
    pending_.clear();
    reset_budget(s);
    next_check_ = s.time + params_.check_interval;
  }
  if (retry_until_ >= 0 && s.time >= retry_until_) {
    model_.dt = base_.dt;  // recovered: back to the configured step
    retry_until_ = -1;
    status_.dt = model_.dt;
  }
  const BucketPose next = limit_bucket(s, target);
  const BucketPose before = s.bucket;
  const StepReport rep = step(model_, s, scratch_, next);
  const double dt = model_.dt;
  // Work the bucket did on the discs this step.
  const double vx = (s.bucket.x - before.x) / dt, vy = (s.bucket.y - before.y) / dt;
  const double w = (s.bucket.angle - before.angle) / dt;
  bucket_work_ -= (rep.fx * vx + rep.fy * vy + rep.torque * w) * dt;

  std::string why;
  bool ok = std::isfinite(rep.fx) && std::isfinite(rep.fy) && std::isfinite(rep.torque);
  if (!ok) why = "non-finite force on the bucket";
  if (ok && rep.max_overlap_ratio > params_.max_overlap_ratio) {
    std::ostringstream os;
    os << "overlap reached " << rep.max_overlap_ratio << " of a radius (limit " << params_.max_overlap_ratio << ")";
    why = os.str();
    ok = false;
  }
  if (ok && !remove_escaped(s)) {
    ok = false;
    why = "non-finite particle position";
  }
  if (!ok) return roll_back(s, why);
  rec.time = s.time;
  rec.dt = dt;
  rec.step = s.step;
  rec.bucket = s.bucket;
  rec.particles = s.size();
  rec.report = rep;
  if (s.time < next_check_) return Outcome::kPending;
  const Outcome o = check(s, true);
  if (o == Outcome::kChecked) next_check_ = s.time + params_.check_interval;
  return o;
}

GuardedStepper::Outcome GuardedStepper::check(State& s, bool renew_baseline) {
  std::string why;
  bool ok = particles_finite(s);
  if (!ok) why = "non-finite particle state";
  if (ok) ok = check_budget(s, renew_baseline, &why);
  if (!ok) return roll_back(s, why);
  good_ = s;
  good_removed_ = status_.removed;
  good_limited_ = status_.bucket_limited;
  consecutive_ = 0;
  return Outcome::kChecked;
}

GuardedStepper::Outcome GuardedStepper::roll_back(State& s, const std::string& why) {
  // Blow-up: back to the last good state.
  ++status_.recoveries;
  ++consecutive_;
  s = good_;
  // The counts describe the accepted run: the re-run repeats these steps.
  status_.removed = good_removed_;
  status_.bucket_limited = good_limited_;
  rebuilds_before_ += scratch_.rebuilds;
  scratch_ = Scratch{};
  reset_budget(s);
  next_check_ = s.time + params_.check_interval;
  if (params_.policy == GuardPolicy::kStop || consecutive_ > params_.max_retries) {
    status_.failed = true;
    status_.message = "stopped at t = " + std::to_string(s.time) + " s: " + why;
    return Outcome::kStopped;
  }
  model_.dt *= params_.retry_factor;
  retry_until_ = s.time + params_.retry_time;
  status_.dt = model_.dt;
  status_.message = "recovered at t = " + std::to_string(s.time) + " s with dt " + std::to_string(model_.dt) +
                    " s: " + why;
  return Outcome::kRolledBack;
}

double max_overlap_ratio(const Model& model, const State& state) {
  State s = state;  // the stages update histories and lists
  Scratch sc;
  stage_neighbours(model, s, sc);
  stage_contacts(model, s, sc);
  double worst = 0;
  for (const PairContact& c : s.pairs) {  // every candidate, asleep or not, in double
    const double overlap = s.radius[c.i] + s.radius[c.j] - std::hypot(s.x[c.i] - s.x[c.j], s.y[c.i] - s.y[c.j]);
    if (overlap > 0) worst = std::max(worst, overlap / std::min(s.radius[c.i], s.radius[c.j]));
  }
  for (const Touch& t : sc.touch_walls) worst = std::max(worst, t.overlap / s.radius[s.wall_pairs[t.k].i]);
  for (const Touch& t : sc.touch_bucket) worst = std::max(worst, t.overlap / s.radius[s.bucket_contacts[t.k].i]);
  return worst;
}

RelaxReport relax_overlaps(const Model& model, State& s, const RelaxParams& par) {
  RelaxReport rep;
  // Normal springs and dashpots only: friction would hold discs in their
  // jammed places, gravity would compete with the push.
  Model m = model;
  m.gravity = Vec2::Zero();
  m.material.friction_particle = m.material.friction_bucket = m.material.friction_wall = 0.0;
  m.material.rolling_friction = 0.0;
  m.sleep.enabled = false;
  m.has_bucket = false;
  rep.initial_overlap = rep.final_overlap = max_overlap_ratio(m, s);
  if (!(rep.initial_overlap > par.trigger_overlap_ratio)) {
    rep.converged = true;
    return rep;
  }
  rep.relaxed = true;
  const State start = s;
  const int n = s.size();
  std::fill(s.vx.begin(), s.vx.end(), 0.0);
  std::fill(s.vy.begin(), s.vy.end(), 0.0);
  std::fill(s.omega.begin(), s.omega.end(), 0.0);
  std::fill(s.asleep.begin(), s.asleep.end(), uint8_t(0));
  Scratch sc;
  const double dt = m.dt, vmax = par.max_speed;
  const int64_t max_steps = int64_t(std::ceil(par.max_time / dt));
  for (rep.steps = 0; rep.steps < max_steps; ++rep.steps) {
    // step() with its integrate stage replaced by the limited, quenched one.
    StepReport r;
    stage_bucket(m, s, s.bucket);
    stage_neighbours(m, s, sc);
    stage_contacts(m, s, sc);
    stage_forces(m, s, sc, r);
    rep.final_overlap = r.max_overlap_ratio;
    if (r.max_overlap_ratio <= par.target_overlap_ratio) break;
    for (int i : sc.awake) {
      double vx = s.vx[i] + sc.fx[i] * s.inv_mass[i] * dt;
      double vy = s.vy[i] + sc.fy[i] * s.inv_mass[i] * dt;
      if (vx * sc.fx[i] + vy * sc.fy[i] < 0.0) vx = vy = 0.0;  // moving against the push: quench
      const double v = std::hypot(vx, vy);
      if (v > vmax) { vx *= vmax / v; vy *= vmax / v; }
      if (!std::isfinite(vx) || !std::isfinite(vy)) vx = vy = 0.0;
      s.vx[i] = vx;
      s.vy[i] = vy;
      s.x[i] += vx * dt;
      s.y[i] += vy * dt;
    }
    ++s.step;
    sc.last_step = s.step;
  }
  rep.converged = rep.final_overlap <= par.target_overlap_ratio;
  for (int i = 0; i < n; ++i)
    rep.max_displacement = std::max(rep.max_displacement, std::hypot(s.x[i] - start.x[i], s.y[i] - start.y[i]));
  // Keep the relaxed positions only: what the caller listed stays as it was.
  State::for_each_disc_field([&](std::string_view name, auto field) {
    if (name != "x" && name != "y") s.*field = start.*field;
  });
  s.time = start.time;
  s.step = start.step;
  s.bucket = start.bucket;
  s.bucket_prev = start.bucket_prev;
  s.pairs.clear();
  s.wall_pairs.clear();
  s.bucket_contacts.clear();
  s.anchor_x.clear();
  s.anchor_y.clear();
  return rep;
}

bool GuardedStepper::advance(State& state, double t_end, const Trajectory& traj) {
  return advance(state, t_end, [&](double t) { return traj.pose_at(t); }, [](const StepRecord&) {});
}

}  // namespace loader_dem
