#include "intake.h"

#include <stdexcept>

#include "loader_dem/command.h"
#include "loader_dem/scene_file.h"
#include "params.h"

namespace loader_dem {

BuiltSession build_session(const std::string& scene_path, const std::vector<std::string>& overrides,
                           double rate, const char* rate_key, double filter_cutoff) {
  const Scene scene = load_scene_file(scene_path, overrides);
  // Settling runs before the node serves anything (or inside ~reset): a
  // mistyped dt or settle time must not hold it for hours.
  const std::string too_long = check_settle_steps(scene);
  if (!too_long.empty()) throw std::invalid_argument("scene: " + too_long);
  const PreparedScene prepared = prepare_scene(scene);
  SessionConfig cfg;
  cfg.sample_period = sample_period(rate, prepared.model.dt, rate_key);
  cfg.filter_cutoff = filter_cutoff;
  return BuiltSession{Session(prepared, cfg, scene.guard), prepared.trajectory, scene.dt_warning};
}

namespace {

template <class E>
std::string take(const loader_dem::BucketTrajectory& msg, const E& epoch, const std::string& pile_frame,
                 const CommandLimits& limits, Session* session) {
  BucketCommand cmd;
  std::string why;
  if (!conv::command_from_msg(msg, epoch, pile_frame, &cmd, &why)) return why;
  Trajectory merged;
  why = merge_command(session->plan(), session->time(), cmd, limits, &merged);
  if (why.empty()) session->set_plan(std::move(merged));
  return why;
}

}  // namespace

std::string take_command(const loader_dem::BucketTrajectory& msg, const conv::Epoch& epoch,
                         const std::string& pile_frame, const CommandLimits& limits, Session* session) {
  return take(msg, epoch, pile_frame, limits, session);
}

std::string take_command(const loader_dem::BucketTrajectory& msg, const ros::Time& epoch,
                         const std::string& pile_frame, const CommandLimits& limits, Session* session) {
  return take(msg, epoch, pile_frame, limits, session);
}

std::string check_candidate(const loader_dem::BucketTrajectory& msg, const conv::Epoch& epoch,
                            const std::string& pile_frame, const CommandLimits& limits, const Session& session,
                            BucketCommand* cmd, double* plan_end) {
  std::string why = check_size(msg.waypoints.size(), limits);
  if (!why.empty()) return why;
  if (!conv::command_from_msg(msg, epoch, pile_frame, cmd, &why)) return why;
  Trajectory merged;
  why = merge_command(session.plan(), session.time(), *cmd, limits, &merged);
  if (why.empty()) *plan_end = merged.end_time();
  return why;
}

}  // namespace loader_dem
