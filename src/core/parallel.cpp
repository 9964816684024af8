// The worker pool and the chunked loops of the step (parallel.h).
#include "parallel.h"

#include <chrono>

#include "scratch.h"

namespace loader_dem {

namespace {

// How long an idle worker spins before it blocks: longer than the gap
// between two loops of one step, short enough not to hold a core between steps.
constexpr auto kSpin = std::chrono::microseconds(200);

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

void chunk_range(int64_t n, int chunks, int c, int64_t* b, int64_t* e) {
  *b = n * c / chunks;
  *e = n * (c + 1) / chunks;
}

}  // namespace

WorkerPool::WorkerPool(int threads) : threads_(threads < 1 ? 1 : threads) {
  for (int k = 1; k < threads_; ++k) pool_.emplace_back(&WorkerPool::worker, this, k);
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(m_);
    stop_ = true;
  }
  go_.notify_all();
  for (auto& t : pool_) t.join();
}

void WorkerPool::run(int64_t n, const std::function<void(int, int64_t, int64_t)>& fn) {
  if (threads_ == 1) {
    fn(0, 0, n);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(m_);
    job_ = &fn;
    n_ = n;
    pending_.store(threads_ - 1, std::memory_order_relaxed);
    generation_.fetch_add(1, std::memory_order_release);
  }
  go_.notify_all();
  int64_t b, e;
  chunk_range(n, threads_, 0, &b, &e);
  fn(0, b, e);
  // A worker that the OS has descheduled (more runnable threads than cores)
  // must get the core back: yield after a short spin.
  for (int polls = 0; pending_.load(std::memory_order_acquire) != 0; ++polls) {
    if (polls < 4096)
      cpu_relax();
    else
      std::this_thread::yield();
  }
}

void WorkerPool::worker(int id) {
  uint64_t seen = 0;
  for (;;) {
    // Spin for the next job, then block.
    const auto until = std::chrono::steady_clock::now() + kSpin;
    int polls = 0;
    while (generation_.load(std::memory_order_acquire) == seen && !stop_.load(std::memory_order_acquire)) {
      if (++polls < 4096) {
        cpu_relax();
      } else {
        std::this_thread::yield();
        if (std::chrono::steady_clock::now() > until) break;
      }
    }
    const std::function<void(int, int64_t, int64_t)>* job;
    int64_t n;
    {
      std::unique_lock<std::mutex> lock(m_);
      go_.wait(lock, [&] { return stop_ || generation_.load() != seen; });
      if (stop_) return;
      seen = generation_.load();
      job = job_;
      n = n_;
    }
    int64_t b, e;
    chunk_range(n, threads_, id, &b, &e);
    (*job)(id, b, e);
    pending_.fetch_sub(1, std::memory_order_acq_rel);
  }
}

WorkerPool* pool_for(const Model& model, Scratch& sc, size_t work) {
  const int t = model.parallel.threads;
  if (t <= 1 || work < size_t(model.parallel.min_contacts)) return nullptr;
  if (!sc.pool || sc.pool->threads() != t) sc.pool = std::make_unique<WorkerPool>(t);
  return sc.pool.get();
}

WorkerPool* chunk_pool(const Model& model, Scratch& sc, int64_t n, int* chunks) {
  WorkerPool* pool = pool_for(model, sc, size_t(n));
  *chunks = pool ? pool->threads() : 1;
  if (int(sc.chunk_overlap.size()) < *chunks) {
    sc.chunk_overlap.resize(*chunks);
    sc.chunk_touching.resize(*chunks);
    sc.chunk_wake.resize(*chunks);
    sc.chunk_outside.resize(*chunks);
  }
  return pool;
}

}  // namespace loader_dem
