// The prescribed bucket (internal): its pose limit, its outline in the world
// frame, the outline's bounding box, the velocity of its material points and
// the work it does. The bucket stage computes the per-step part once
// (BucketStep); contacts, forces, sleep and the guard read it.
#pragma once

#include <vector>

#include "loader_dem/model.h"
#include "loader_dem/state.h"

namespace loader_dem {

// Bounding box [x0, x1] x [y0, y1] of a polyline's vertices [m].
struct Box { double x0, x1, y0, y1; };
// Written into `out` field by field: a Box returned by value is stored in
// 8-byte pieces and copied on in 16-byte ones, which the CPU cannot
// forward from those stores, so the copy waits for them to retire.
void bounding_box(const std::vector<Vec2>& pts, Box& out);

// The bucket over one step, from State::bucket_prev to State::bucket.
struct BucketStep {
  bool present = false;       // the model has a bucket with at least one segment
  std::vector<Vec2> outline;  // outline at State::bucket, world frame [m]; empty when absent
  Box box{0, 0, 0, 0};        // bounding box of `outline` [m]
  double turn = 0;            // rotation over the step, bucket.angle - bucket_prev.angle [rad]
  // cos and sin of an angle, kept with the angle they were taken of: a
  // bucket that does not turn needs no new ones.
  struct Trig {
    bool valid = false;
    double of = 0, c = 1, s = 0;  // angle [rad], its cos and sin [-]
  };
  Trig angle_trig;  // of the bucket's angle
  Trig back_trig;   // of -turn
  double tip_x = 0, tip_y = 0;    // tip now [m]
  double prev_x = 0, prev_y = 0;  // tip one step earlier [m]

  // Velocity of the bucket material point now at (px, py) over a step of
  // dt [s], from the discrete rigid displacement
  // p - (tip_prev + R(-turn) (p - tip)) [m/s].
  void velocity_at(double px, double py, double dt, double* vx, double* vy) const {
    const double qx = px - tip_x, qy = py - tip_y;
    const double c = back_trig.c, s = back_trig.s;
    *vx = (px - (prev_x + c * qx - s * qy)) / dt;
    *vy = (py - (prev_y + s * qx + c * qy)) / dt;
  }
};

// Fills `out` for the state's bucket after the bucket stage moved it.
void update_bucket_step(const Model& model, const State& state, BucketStep& out);

// `target`, or the pose reached from `from` towards it at most `max_move`
// [m] away and `max_turn` [rad] turned; *limited says whether it was capped.
BucketPose limit_bucket_pose(const BucketPose& from, const BucketPose& target, double max_move, double max_turn,
                             bool* limited);

// Work the bucket did on the discs over the step from state.bucket_prev to
// state.bucket of length dt [s], given the force (fx, fy) [N] and torque [N*m]
// of the discs on it [J].
double bucket_work(const State& state, double dt, double fx, double fy, double torque);

}  // namespace loader_dem
