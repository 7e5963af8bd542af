// The CPU backend's one pool of threads (docs/DESIGN.md §4). run(count, task) hands out task
// indices one at a time from a shared counter, and the calling thread works beside the pool's
// threads, so a thread that the OS has descheduled (another process holding its core) simply
// takes fewer tasks instead of holding everyone up at a barrier. Waiting is passive: after a
// short spin (back-to-back operations find the threads awake) a thread sleeps on a futex
// (condition variable or std::atomic::wait), which gives its core back to whoever needs it.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace gladius::cpu {

class ThreadPool {
 public:
  // threads >= 1 in all, the calling thread included (threads - 1 are started).
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  // Calls task(i, thread) once for every i in [0, count), thread in [0, threads()) naming the
  // thread that runs it (0: the caller), and returns when all have finished. Tasks must not
  // throw and must not call run(). Which thread runs which task varies from call to call, so a
  // task's result must not depend on `thread` (it only picks per-thread scratch).
  template <class F>
  void run(int count, const F& task) {
    if (count <= 0) return;
    if (count == 1 || workers_.empty()) {
      for (int i = 0; i < count; ++i) task(i, 0);
      return;
    }
    dispatch(count, &invoke<F>, &task);
  }

 private:
  using TaskFunction = void (*)(const void* context, int task, int thread);
  struct Job {
    TaskFunction function = nullptr;
    const void* context = nullptr;
    int count = 0;
    std::uint32_t generation = 0;
  };

  template <class F>
  static void invoke(const void* context, int task, int thread) {
    (*static_cast<const F*>(context))(task, thread);
  }

  void dispatch(int count, TaskFunction function, const void* context);
  // Runs tasks of `job` until none is left; tasks of a later job are never taken.
  void work(const Job& job, int thread);
  void worker_loop(int thread);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  Job job_;                                  // guarded by mutex_
  int sleeping_ = 0;                         // guarded by mutex_
  bool stopping_ = false;                    // guarded by mutex_
  std::atomic<std::uint32_t> published_{0};  // job_.generation, readable without the lock
  // (generation << 32) | next task index: a thread that slept through a job cannot take a task
  // of the next one with the old job's function.
  std::atomic<std::uint64_t> next_{0};
  std::atomic<int> unfinished_{0};
};

}  // namespace gladius::cpu
