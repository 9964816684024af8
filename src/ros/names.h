// Every topic, service, frame and parameter name the ROS wrapper uses, in one
// place. Topics and services are relative to the node's namespace ("~" ones
// to the node itself); config/node.yaml documents each parameter.
#pragma once

namespace loader_dem {
namespace names {

// Topics
constexpr const char* kTrajectoryTopic = "bucket_trajectory";   // in: BucketTrajectory
constexpr const char* kForceTopic = "resistive_force";          // out: ResistiveForce
constexpr const char* kWrenchTopic = "wrench";                  // out: geometry_msgs/WrenchStamped
constexpr const char* kMarkersTopic = "markers";                // out: visualization_msgs/MarkerArray
constexpr const char* kDiagnosticsTopic = "/diagnostics";       // out: diagnostic_msgs/DiagnosticArray
constexpr const char* kSceneTrajectoryTopic = "scene_trajectory";  // out, latched: the scene's own plan
constexpr const char* kTfTopic = "/tf";                         // in (pose_source tf): tf2_msgs/TFMessage
constexpr const char* kTfStaticTopic = "/tf_static";            // in (pose_source tf), latched

// Services (private, ~name)
constexpr const char* kResetService = "reset";            // std_srvs/Trigger
constexpr const char* kSaveStateService = "save_state";   // SaveState
constexpr const char* kLoadStateService = "load_state";   // LoadState
constexpr const char* kPredictService = "predict";        // Predict
constexpr const char* kGetStateService = "get_state";     // GetState
constexpr const char* kPredictBatchService = "predict_batch";  // PredictBatch

// Default frames
constexpr const char* kDefaultPileFrame = "pile";
constexpr const char* kDefaultBucketFrame = "bucket";

// Parameters (private, ~name)
constexpr const char* kParamScene = "scene";                     // scene YAML path
constexpr const char* kParamSceneOverrides = "scene_overrides";  // list of "key=value"
constexpr const char* kParamPileFrame = "pile_frame";
constexpr const char* kParamBucketFrame = "bucket_frame";
constexpr const char* kParamPoseSource = "pose_source";          // trajectory | tf
constexpr const char* kParamForceRate = "force_rate";            // [Hz] sim time
constexpr const char* kParamMarkerRate = "marker_rate";          // [Hz] wall time
constexpr const char* kParamDiagnosticsRate = "diagnostics_rate";  // [Hz] wall time
constexpr const char* kParamTfRate = "tf_rate";                  // [Hz] sim time, tf sampling
constexpr const char* kParamTfTimeout = "tf_timeout";            // [s] wait for tf before holding
constexpr const char* kParamTfMaxFuture = "tf_max_future";       // [s] tf stamped further ahead is refused
constexpr const char* kParamTfMaxFrames = "tf_max_frames";       // [-] distinct frames the tf buffer may hold
constexpr const char* kParamTfMaxRate = "tf_max_rate";           // [Hz] a frame's samples kept at most this often
constexpr const char* kParamFilterCutoff = "filter_cutoff";      // [Hz]
constexpr const char* kParamMaxSpeed = "limits/max_speed";             // [m/s]
constexpr const char* kParamMaxAngularRate = "limits/max_angular_rate";  // [rad/s]
constexpr const char* kParamMaxWaypoints = "limits/max_waypoints";     // [-]
constexpr const char* kParamMaxPredict = "limits/max_predict_time";    // [s]
constexpr const char* kParamMaxBatchSeconds = "limits/max_batch_seconds";      // [s] sim time, whole batch
constexpr const char* kParamMaxResponseSamples = "limits/max_response_samples";  // [-] ~predict, ~predict_batch
constexpr const char* kParamMaxBatchCandidates = "limits/max_batch_candidates";  // [-]
constexpr const char* kParamPredictThreads = "predict_threads";  // [-] ~predict_batch workers
constexpr const char* kParamPredictNice = "predict_nice";        // [-] niceness added to prediction threads
constexpr const char* kParamStartTolerance = "limits/start_tolerance";  // [m]
constexpr const char* kParamMaxHorizon = "limits/max_horizon";        // [s]
constexpr const char* kParamWorkspaceXMin = "workspace/x_min";   // [m]
constexpr const char* kParamWorkspaceXMax = "workspace/x_max";
constexpr const char* kParamWorkspaceZMin = "workspace/z_min";
constexpr const char* kParamWorkspaceZMax = "workspace/z_max";
constexpr const char* kParamWorkspacePitchMin = "workspace/pitch_min";  // [rad]
constexpr const char* kParamWorkspacePitchMax = "workspace/pitch_max";
constexpr const char* kParamMaxLag = "max_lag";                  // [s]
constexpr const char* kParamMaxClockJump = "max_clock_jump";     // [s] forward jump that re-anchors
constexpr const char* kParamStepBudget = "step_budget";          // [s] wall per stepping batch
constexpr const char* kParamWarnPeriod = "warn_period";          // [s] log throttle
constexpr const char* kParamMarkerSpeedMax = "marker_speed_max";      // [m/s]
constexpr const char* kParamMarkerForceScale = "marker_force_scale";  // [m/N]
constexpr const char* kParamStateDir = "state_dir";              // checkpoint folder
constexpr const char* kParamMaxStateBytes = "max_state_bytes";   // [bytes] largest checkpoint read
constexpr const char* kParamMaxSavedStates = "limits/max_saved_states";      // [-] files in state_dir
constexpr const char* kParamMaxStateDirBytes = "limits/max_state_dir_bytes";  // [bytes] all of state_dir

constexpr const char* kPoseSourceTrajectory = "trajectory";
constexpr const char* kPoseSourceTf = "tf";

// Diagnostics status name and marker namespaces
constexpr const char* kDiagnosticsName = "loader_dem: simulation";
constexpr const char* kMarkerNsParticles = "particles";
constexpr const char* kMarkerNsBucket = "bucket";
constexpr const char* kMarkerNsSurface = "pile_surface";
constexpr const char* kMarkerNsWalls = "walls";
constexpr const char* kMarkerNsForce = "force";

// bag_predict output topics
constexpr const char* kBagForceTopic = "/resistive_force";
constexpr const char* kBagWrenchTopic = "/wrench";
constexpr const char* kBagTrajectoryTopic = "/bucket_trajectory";

}  // namespace names
}  // namespace loader_dem
