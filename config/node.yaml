# Parameters of the loader_dem node (src/ros/params.cpp reads them all in one
# function; src/ros/names.h holds the names). Load into the node's private
# namespace (launch/dem.launch does). Every key: meaning [unit], default.

# The scene: pile, material, bucket shape (the schema is config/paper.yaml).
# scene: ""                 # scene YAML path, default: this package's config/paper.yaml
scene_overrides: []         # "key=value" scene overrides, e.g. ["pile.count=60"], default []
                            #   ~reset re-reads scene and scene_overrides. A string is read as the
                            #   YAML list it spells (rosrun stores _scene_overrides:="[pile.count=60]"
                            #   as one); a string that is not a list, or a list item that is not a
                            #   string, stops the node with a message saying how to pass it.
                            # Every parameter is type-checked: a number given as a string ('50'), a
                            # string given as a number or a bool, stops the node naming the key.
                            # Unknown keys in the node's private namespace are warned about by name.

pile_frame: pile            # frame of the DEM plane (its x-z plane; x forward, z up), default pile;
                            #   no leading '/' (tf2 refuses such frame ids in every lookup)
bucket_frame: bucket        # frame at the bucket tip, x from heel to tip, default bucket
pose_source: trajectory     # trajectory | tf, default trajectory:
                            #   trajectory: follow bucket_trajectory and broadcast pile -> bucket on tf;
                            #   tf: read pile -> bucket from tf2 (the loader's kinematics) instead

force_rate: 100             # ResistiveForce / wrench / tf samples per SIMULATED second [Hz], default 100;
                            #   1/(force_rate*dt) must be a whole number of DEM steps (rounded)
marker_rate: 20             # markers per wall-clock second, built only while subscribed [Hz], default 20,
                            #   within [0.001, 1000]
diagnostics_rate: 1         # /diagnostics per wall-clock second (also while /clock is paused) [Hz], default 1,
                            #   within [0.001, 1000]; the master is checked at the same rate
tf_rate: 200                # pose_source tf: tf samples per simulated second [Hz], default 200, within [0.001, 1e5];
                            #   the simulation steps only as far as tf is known, so at a slow rate it
                            #   waits for each sample and then steps a whole period
tf_timeout: 0.25            # pose_source tf: wait this long for a tf sample, then hold the pose [s], default 0.25
tf_max_future: 1.0          # pose_source tf: a transform stamped more than this ahead of ROS time
                            #   would make tf2 drop every later real one (TF_OLD_DATA); the node drops
                            #   it (and clears its tf buffer should one get in), counts it
                            #   (tf_future_stamps) and warns [s], default 1.0
tf_max_frames: 256          # pose_source tf: most distinct frame names the node's tf buffer holds [-], default 256,
                            #   within [2, 1e6]. tf2 keeps every name it has seen for good, so a transform naming
                            #   a frame beyond them is refused, counted (tf_rejected, tf_frames_refused;
                            #   tf_frames = names held) and warned about (throttled). A loader's tree has tens
                            #   of frames; other frames on /tf count too
tf_max_rate: 1000           # pose_source tf: a frame's (non-static) sample is kept only when stamped at least
                            #   1/tf_max_rate after that frame's newest one [Hz], default 1000, within [1, 1e6];
                            #   faster, repeated or out-of-order samples are dropped and counted (tf_thinned), not
                            #   warned about. tf2 keeps every sample within its 30 s cache of a frame's newest, so
                            #   this bounds a frame to 30 x tf_max_rate + 1 samples, and the buffer to that times
                            #   tf_max_frames (docs/ros.md, Bounds)
filter_cutoff: 10           # cutoff f_c of the first-order low-pass on the force [Hz], default 10;
                            #   0 = no filtering (filtered = raw per step). See msg/ResistiveForce.msg

limits:                     # a bucket_trajectory (or predict request) breaking any of these is rejected whole
  max_speed: 1.0            # tip speed between consecutive waypoints [m/s], default 1.0 (paper: 0.05)
  max_angular_rate: 2.0     # pitch rate between consecutive waypoints [rad/s], default 2.0
  max_waypoints: 10000      # longest trajectory [-], default 10000
  start_tolerance: 0.001    # a waypoint exactly at the switch time may differ from the current
                            #   pose by this much [m] / [rad] (else it is a jump), default 0.001
  max_predict_time: 30      # longest ~predict run [s] of sim time, default 30
  max_batch_candidates: 64  # most candidates in one ~predict_batch request [-], default 64, within [1, 1024];
                            #   more is refused whole, before anything is copied or run
  max_batch_seconds: 120    # ~predict_batch: simulated seconds summed over a request's candidates (each from
                            #   the live sim time to its last waypoint plus extra_time) [s], default 120; a request
                            #   over it is refused whole, before anything runs, with both numbers. Each
                            #   candidate alone is also held to max_predict_time (rejected by its index)
  max_response_samples: 1000000  # most samples one ~predict or ~predict_batch response holds (simulated seconds
                            #   over the sample period, summed over the candidates) [-], default 1e6 (about
                            #   100 MB of response); a request over it is refused whole, before anything runs
  max_saved_states: 100     # most regular files ~save_state leaves in state_dir [-], default 100, >= 1
  max_state_dir_bytes: 1073741824  # most bytes of regular files ~save_state leaves in state_dir [bytes],
                            #   default 1073741824 (1 GiB), at most 1e15
  max_horizon: 3600         # a command's header.stamp may lie at most this far before or after the
                            #   simulation's current time, and its last waypoint at most this far after;
                            #   beyond, it is rejected (a wrong clock or a corrupted stamp) [s], default 3600

workspace:                  # every waypoint's tip pose must lie inside, pile frame
  x_min: -0.5               # [m], default -0.5
  x_max: 1.5                # [m], default 1.5
  z_min: -0.2               # [m], default -0.2
  z_max: 1.5                # [m], default 1.5
  pitch_min: -1.6           # [rad], default -1.6
  pitch_max: 1.6            # [rad], default 1.6

predict_threads: 2          # ~predict_batch worker threads, each running whole candidates [-], default 2,
                            #   within [1, 256]; they share the CPU with the live simulation's thread
predict_nice: 10            # ~predict and ~predict_batch step on threads of their own whose Linux niceness is
                            #   this much above the node's, so under a full CPU the live simulation's thread
                            #   runs first and the predictions take what is left [-], default 10, within [0, 19];
                            #   0 = the node's priority
max_lag: 0.1                # behind ROS time by more than this = "cannot keep up": diagnostics WARN
                            #   and a throttled warning [s], default 0.1
max_clock_jump: 10          # ROS time moving forward by more than this between two readings of the
                            #   stepping thread (a simulator restarted far ahead, a bag skipped) re-anchors
                            #   the sim clock instead of simulating the gap, as a backward jump always does;
                            #   both counted in /diagnostics (time_jumps_forward / _backward) [s], default 10;
                            #   at least 10 x step_budget
step_budget: 0.01           # wall time per stepping batch before other callbacks get the lock [s], default 0.01,
                            #   within [1e-4, 1]
warn_period: 5              # repeated warnings are throttled to one per this period [s], default 5
marker_speed_max: 0.1       # particle speed drawn fully red (slow ones are sand) [m/s], default 0.1
marker_force_scale: 0.002   # force arrow length per newton of width-scaled force [m/N], default 0.002, at most 1e3

# Checkpoints. ~save_state and ~load_state take a NAME (the srv field `path`), a
# plain file name inside state_dir: absolute paths, '/', '.', '..' and control
# characters are refused; a link, FIFO, device or directory is neither read nor
# replaced; writes are atomic (temporary + rename). Anything that cannot be read
# gets one answer, "no readable checkpoint named NAME in state_dir".
# state_dir: ""             # absolute folder of the checkpoints, created (0700) at startup if
                            #   missing; default "" = $ROS_HOME/loader_dem/states ($HOME/.ros without
                            #   ROS_HOME). The node sets ~state_dir to the folder it uses.
max_state_bytes: 1073741824 # largest checkpoint ~load_state reads [bytes], default 1073741824 (1 GiB)
# ~save_state refuses a checkpoint that would leave state_dir holding more than
# limits/max_saved_states regular files or more than limits/max_state_dir_bytes
# bytes (both under limits: above); every regular file in the folder counts,
# the one the name replaces only once, at its new size.
