# One candidate of a ~predict_batch call (srv/PredictBatch.srv): its
# profile and the metrics a planner compares candidates by. Forces in the
# pile frame, scaled to the bucket width W, exactly as ~predict gives them.
string id               # the request's ids[k], or "k" when ids was empty
bool accepted           # false: rejected before it ran, `error` says why; the arrays are empty
string error            # why it was rejected, or why the guard stopped it (then accepted is true
                        #   and guard_ok false); empty when it ran to its end
# The profile, one entry per sample (see Predict.srv)
float64[] time          # sim time [s]
float64[] x_over_l      # [-]
float64[] force_x       # [N]
float64[] force_z       # [N]
float64[] torque_y      # [N*m], about +y through the tip
float64[] filtered_force_x  # [N]
float64[] filtered_force_z  # [N]
# Metrics of the candidate's run, width-scaled (docs/ros.md#predict_batch)
float64 peak_resistive_force  # largest force against the motion over the samples [N]
float64 mean_resistive_force  # its mean over the samples [N]
float64 max_torque            # largest |torque about the tip| [N*m]
float64 work                  # work done by the bucket on the pile [J]
float64 payload               # mass of the discs inside the bucket at the end [kg]
float64 fill_ratio            # their area over the bucket's area [-]
float64 spilled_mass          # mass of the discs that were inside and left [kg]
bool guard_ok                 # the numerical guard released every step (no stop)
float64 predicted_seconds     # simulated seconds this candidate ran [s]
float64 wall_seconds          # wall-clock time it took on its worker thread [s]
