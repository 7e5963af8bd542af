// thread_pool.hpp: hand-off through a generation number, tasks through a tagged counter,
// completion through a counter the caller waits on.
#include "host/cpu/thread_pool.hpp"

#include <chrono>

namespace gladius::cpu {
namespace {

// About 30 to 60 microseconds of polling before sleeping: long enough that the next operation of
// an iteration (a few microseconds of serial work away) finds the threads awake, short enough
// that a thread waiting on a descheduled peer soon hands its core back.
constexpr int kSpinRounds = 2000;

void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#else
  std::this_thread::yield();
#endif
}

}  // namespace

ThreadPool::ThreadPool(int threads) {
  const int extra = threads > 1 ? threads - 1 : 0;
  workers_.reserve(static_cast<std::size_t>(extra));
  for (int t = 1; t <= extra; ++t) workers_.emplace_back([this, t] { worker_loop(t); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  for (auto& w : workers_) w.join();
}

void ThreadPool::dispatch(int count, TaskFunction function, const void* context) {
  Job job;
  bool notify = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job = Job{function, context, count, job_.generation + 1};
    job_ = job;
    unfinished_.store(count, std::memory_order_relaxed);
    next_.store(static_cast<std::uint64_t>(job.generation) << 32, std::memory_order_relaxed);
    published_.store(job.generation, std::memory_order_release);
    notify = sleeping_ > 0;
  }
  if (notify) wake_.notify_all();
  work(job, 0);
  // Wait for tasks that other threads took and are still running.
  for (int spin = 0; spin < kSpinRounds; ++spin) {
    if (unfinished_.load(std::memory_order_acquire) == 0) return;
    cpu_relax();
  }
  for (int left = unfinished_.load(std::memory_order_acquire); left != 0;
       left = unfinished_.load(std::memory_order_acquire)) {
    unfinished_.wait(left, std::memory_order_acquire);
  }
}

void ThreadPool::work(const Job& job, int thread) {
  const std::uint64_t tag = static_cast<std::uint64_t>(job.generation) << 32;
  std::uint64_t state = next_.load(std::memory_order_relaxed);
  for (;;) {
    if ((state & ~0xffffffffULL) != tag) return;  // a later job: not ours to run
    const auto index = static_cast<int>(state & 0xffffffffULL);
    if (index >= job.count) return;
    if (!next_.compare_exchange_weak(state, state + 1, std::memory_order_acq_rel,
                                     std::memory_order_relaxed)) {
      continue;
    }
    job.function(job.context, index, thread);
    if (unfinished_.fetch_sub(1, std::memory_order_acq_rel) == 1) unfinished_.notify_one();
    state = next_.load(std::memory_order_relaxed);
  }
}

void ThreadPool::worker_loop(int thread) {
  std::uint32_t seen = 0;
  for (;;) {
    bool fresh = false;
    for (int spin = 0; spin < kSpinRounds; ++spin) {
      if (published_.load(std::memory_order_acquire) != seen) {
        fresh = true;
        break;
      }
      cpu_relax();
    }
    Job job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      if (!fresh) {
        ++sleeping_;
        wake_.wait(lock, [&] { return stopping_ || job_.generation != seen; });
        --sleeping_;
      }
      if (stopping_) return;
      job = job_;
    }
    seen = job.generation;
    work(job, thread);
  }
}

}  // namespace gladius::cpu
