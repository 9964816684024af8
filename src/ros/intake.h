// What the node and bag_predict share between a scene file and a command
// message: the session builder (scene file + overrides -> PreparedScene ->
// Session with its sample period and filter) and the command intake
// (convert, validate, merge, set the plan).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "loader_dem/BucketTrajectory.h"
#include "loader_dem/session.h"
#include "conversions.h"

namespace loader_dem {

struct BuiltSession {
  Session session;
  Trajectory scene_plan;   // the scene's own bucket motion, in sim time
  std::string dt_warning;  // set when the scene accepted an unsafe dt
};

// Loads `scene_path` with the "key=value" overrides, builds and settles the
// pile, and starts a Session sampling at `rate` [Hz] (ParamError naming
// `rate_key` when it is faster than the DEM step) with the low-pass cutoff
// `filter_cutoff` [Hz]. Throws on a bad scene, and std::invalid_argument
// before building when settling may take more than kMaxSettleSteps
// (check_settle_steps, scene_file.h).
BuiltSession build_session(const std::string& scene_path, const std::vector<std::string>& overrides,
                           double rate, const char* rate_key, double filter_cutoff);

// The command intake: `msg` -> BucketCommand through `epoch` (its frame must
// be pile_frame), merged into the session's plan at its time under
// `limits` (merge_command, which holds it to max_plan_points), and set. Empty
// when accepted, else the reason; the plan is then untouched.
std::string take_command(const loader_dem::BucketTrajectory& msg, const conv::Epoch& epoch,
                         const std::string& pile_frame, const CommandLimits& limits, Session* session);
std::string take_command(const loader_dem::BucketTrajectory& msg, const ros::Time& epoch,
                         const std::string& pile_frame, const CommandLimits& limits, Session* session);

// The same intake for a candidate that runs on a copy (~predict_batch):
// the length first (before any waypoint is converted), then the conversion
// and the merge into `session`'s plan (with take_command's bound), checked
// without changing it. Empty
// when acceptable, and *cmd is the command and *plan_end the sim time [s]
// its merged plan ends; else the reason.
std::string check_candidate(const loader_dem::BucketTrajectory& msg, const conv::Epoch& epoch,
                            const std::string& pile_frame, const CommandLimits& limits, const Session& session,
                            BucketCommand* cmd, double* plan_end);

}  // namespace loader_dem
