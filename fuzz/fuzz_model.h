// The model the checkpoint fuzzer reads against, shared with the program
// that wrote its seed corpus (make_checkpoint_seeds.cpp): the paper's
// material and bucket, a floor and a back wall. read_checkpoint() rejects a
// checkpoint from any other model, so the seeds must come from this one.
#pragma once

#include "loader_dem/model.h"

namespace loader_dem {

inline Model fuzz_model() {
  Model m;
  m.walls = {Polyline{{Vec2(-0.5, 0.0), Vec2(0.3, 0.0), Vec2(0.3, 0.5)}}};
  m.bucket.outline.points = {Vec2(0, 0), Vec2(-0.1, 0), Vec2(-0.1, 0.08), Vec2(-0.075, 0.095)};
  m.domain = Domain{-0.5, 1.5, -0.2, 1.5};
  m.sleep.enabled = false;
  return m;
}

}  // namespace loader_dem
