// A small persistent worker pool (internal) for the step's data-parallel loops.
// Work is split into fixed contiguous chunks, one per thread, so a loop that
// writes per-item results gives the same bytes for any thread count; the
// order-dependent sums stay in a fixed order.
//
// A step runs a few short loops, so waking sleeping threads through a
// condition variable for each would cost more than the loop. Workers spin
// on the job counter for a while after each job and only then block.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace loader_dem {

struct Model;
struct Scratch;

class WorkerPool {
 public:
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;
  int threads() const { return threads_; }
  // Calls fn(chunk, begin, end) for chunk = 0..threads-1 over [0, n), in
  // parallel, and returns when all are done. Chunk c always gets the same range.
  void run(int64_t n, const std::function<void(int, int64_t, int64_t)>& fn);

 private:
  void worker(int id);
  int threads_;
  std::vector<std::thread> pool_;
  std::mutex m_;
  std::condition_variable go_;
  const std::function<void(int, int64_t, int64_t)>* job_ = nullptr;
  int64_t n_ = 0;
  std::atomic<uint64_t> generation_{0};
  std::atomic<int> pending_{0};
  std::atomic<bool> stop_{false};
};

// A scratch's pool (Scratch::pool). A copy of a scratch starts without one
// and makes its own on demand: two steppers never share workers.
struct PoolSlot : std::unique_ptr<WorkerPool> {
  PoolSlot() = default;
  PoolSlot(const PoolSlot&) : std::unique_ptr<WorkerPool>() {}
  PoolSlot& operator=(const PoolSlot&) {
    reset();
    return *this;
  }
  PoolSlot(PoolSlot&&) = default;
  PoolSlot& operator=(PoolSlot&&) = default;
  PoolSlot& operator=(std::unique_ptr<WorkerPool>&& p) {
    std::unique_ptr<WorkerPool>::operator=(std::move(p));
    return *this;
  }
};

// The scratch's pool when `model` asks for threads and `work` items justify
// them, else nullptr (run serially).
WorkerPool* pool_for(const Model& model, Scratch& scratch, size_t work);

// pool_for over n items, with the scratch's per-chunk vectors sized for its
// chunk count (*chunks: the pool's threads, or 1 without a pool).
WorkerPool* chunk_pool(const Model& model, Scratch& scratch, int64_t n, int* chunks);

// Runs fn(chunk, begin, end) over [0, n): in parallel chunks on the pool
// when pool_for gives one, else as chunk 0 alone. Returns the chunk count;
// the per-chunk vectors of the scratch hold at least that many entries.
// A template so that the serial case calls fn directly: a std::function
// around a lambda with several captures costs an allocation per call.
template <class Fn>
int for_chunks(const Model& model, Scratch& scratch, int64_t n, Fn&& fn) {
  int chunks = 1;
  WorkerPool* pool = chunk_pool(model, scratch, n, &chunks);
  if (pool)
    pool->run(n, std::function<void(int, int64_t, int64_t)>(std::ref(fn)));
  else
    fn(0, int64_t(0), n);
  return chunks;
}

}  // namespace loader_dem
