#include "tf_follow.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <tf2/exceptions.h>

#include "conversions.h"

namespace loader_dem {

TfFollower::TfFollower(std::string pile, std::string bucket, double rate, double timeout,
                       const CommandLimits& limits)
    : pile_(std::move(pile)), bucket_(std::move(bucket)), period_(1.0 / rate), timeout_(timeout),
      limits_(limits) {}

void TfFollower::restart(double t, const BucketPose& pose) {
  samples_.assign(1, Waypoint{t, pose});
  known_until_ = t;
  have_pose_ = false;
}

std::string TfFollower::take_problem() {
  std::string p;
  p.swap(problem_);
  return p;
}

bool TfFollower::extend(const tf2::BufferCore& buffer, const ros::Time& epoch, double t_now, double t_max,
                        const ros::Time& latest, Trajectory* plan) {
  return extend(buffer, conv::nanoseconds(epoch), t_now, t_max, latest, plan);
}

bool TfFollower::extend(const tf2::BufferCore& buffer, int64_t epoch_ns, double t_now, double t_max,
                        const ros::Time& latest, Trajectory* plan) {
  const conv::Epoch epoch{epoch_ns};
  bool extended = false;
  // The session is at t_now: samples before the last one at or before it
  // are behind it for good. The rest are the plan it steps through; keeping
  // fewer would make the bucket jump to the newest ones.
  while (samples_.size() > 1 && samples_[1].t <= t_now) samples_.pop_front();
  // A session far behind the clock gets its plan a bounded stretch at a
  // time, of at least one period: a shorter stretch never reaches the next
  // sample, and the session, which steps only as far as tf is known, would
  // stand still.
  t_max = std::min(t_max, t_now + std::max(kAhead, period_));
  while (known_until_ + period_ <= t_max + 1e-9) {
    const double t = known_until_ + period_;
    const ros::Time stamp = conv::stamp_of(epoch, t);
    const BucketPose last = samples_.back().pose;
    BucketPose pose = last;
    std::string why;
    bool got = false;
    try {
      const auto tr = buffer.lookupTransform(pile_, bucket_, stamp);
      got = conv::pose_from_transform(tr.transform, &pose, &why);
    } catch (const std::exception& e) {
      // tf2::TransformException, or a std::runtime_error from tf2's 32-bit
      // time arithmetic: the same as no sample.
      if (conv::seconds_between(stamp, latest) < timeout_) break;  // not there yet: wait for it
      why = e.what();
    }
    if (got) {
      // tf gives the angle in (-pi, pi]: take the turn nearest the last
      // pose, so a bucket turning through +-pi turns on instead of being
      // rate-limited back the long way round.
      pose.angle = last.angle + std::remainder(pose.angle - last.angle, 2.0 * M_PI);
      const std::string outside = check_pose(pose, limits_);
      if (!outside.empty()) {
        got = false;
        why = "tf pose " + outside;
      }
    }
    if (!got) {
      pose = last;
    } else if (have_pose_) {
      const double d = std::hypot(pose.x - last.x, pose.y - last.y);
      const double dmax = limits_.max_speed * period_;
      if (d > dmax) {
        pose.x = last.x + (pose.x - last.x) * dmax / d;
        pose.y = last.y + (pose.y - last.y) * dmax / d;
        why = "tf pose moves faster than limits/max_speed; rate-limited";
      }
      const double amax = limits_.max_angular_rate * period_;
      const double da = pose.angle - last.angle;
      if (std::abs(da) > amax) {
        pose.angle = last.angle + std::copysign(amax, da);
        why = "tf pose turns faster than limits/max_angular_rate; rate-limited";
      }
    }
    if (got) have_pose_ = true;
    if (!why.empty()) {
      ++problems_;
      problem_ = why;
    }
    samples_.push_back({t, pose});
    known_until_ = t;
    extended = true;
  }
  if (extended) *plan = Trajectory(std::vector<Waypoint>(samples_.begin(), samples_.end()));
  return extended;
}

}  // namespace loader_dem
