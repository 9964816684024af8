// The step pipeline (see step.h), with optional per-stage timing.
#include "loader_dem/step.h"

#include <chrono>

namespace loader_dem {

const char* stage_name(int stage) {
  static const char* names[kStageCount] = {"bucket", "neighbours", "contacts",
                                           "forces", "integrate", "sleep"};
  return stage >= 0 && stage < kStageCount ? names[stage] : "?";
}

WorkerPool* pool_for(const Model& model, Scratch& sc, size_t work) {
  const int t = model.parallel.threads;
  if (t <= 1 || work < size_t(model.parallel.min_contacts)) return nullptr;
  if (!sc.pool || sc.pool->threads() != t) sc.pool = std::make_unique<WorkerPool>(t);
  return sc.pool.get();
}

int for_chunks(const Model& model, Scratch& sc, int64_t n,
               const std::function<void(int, int64_t, int64_t)>& fn) {
  WorkerPool* pool = pool_for(model, sc, size_t(n));
  const int chunks = pool ? pool->threads() : 1;
  if (int(sc.chunk_overlap.size()) < chunks) {
    sc.chunk_overlap.resize(chunks);
    sc.chunk_touching.resize(chunks);
    sc.chunk_wake.resize(chunks);
  }
  if (pool)
    pool->run(n, fn);
  else
    fn(0, 0, n);
  return chunks;
}

void stage_bucket(const Model&, State& s, const BucketPose& next) {
  s.bucket_prev = s.bucket;
  s.bucket = next;
}

StepReport step(const Model& model, State& s, Scratch& sc, const BucketPose& bucket_next) {
  StepReport rep;
  if (sc.last_step != s.step) {  // a different state, or the first step: start afresh
    sc.grid_valid = sc.lists_valid = false;
    sc.wake.clear();
    sc.bucket_at_wake_scan.clear();
  }
  using clock = std::chrono::steady_clock;
  clock::time_point t0;
  auto tic = [&] { if (sc.profile) t0 = clock::now(); };
  auto toc = [&](int st) {
    if (sc.profile) sc.stage_seconds[st] += std::chrono::duration<double>(clock::now() - t0).count();
  };
  tic(); stage_bucket(model, s, bucket_next); toc(kStageBucket);
  tic(); stage_neighbours(model, s, sc); toc(kStageNeighbours);
  tic(); stage_contacts(model, s, sc); toc(kStageContacts);
  tic(); stage_forces(model, s, sc, rep); toc(kStageForces);
  tic(); stage_integrate(model, s, sc); toc(kStageIntegrate);
  tic(); stage_sleep(model, s, sc); toc(kStageSleep);
  s.time += model.dt;
  ++s.step;
  sc.last_step = s.step;
  rep.awake = int(sc.awake.size());
  return rep;
}

}  // namespace loader_dem
