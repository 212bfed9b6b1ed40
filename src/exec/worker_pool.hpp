// A small fork/join pool for the force engine's batches (private).
//
// Batches here last a few microseconds, and an OpenMP fork/join costs about 3 µs on the 2-core CI
// VM, whose core-to-core round trip is 0.65 µs. This pool publishes a batch on one cache line
// (epoch, task counter, function); workers spin on it for a while after each batch (then sleep),
// and every thread, the caller included, claims tasks one at a time from the shared counter, so a
// late worker simply takes fewer tasks and a batch never waits on a sleeping thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace gmapp::exec::detail {

class WorkerPool {
 public:
  /// threads >= 1 in all (the caller counts as one).
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return threads_; }

  /// Calls fn(task, thread) once for every task in [0, n), thread in [0, threads()); returns when
  /// all are done. n < 2^32. Not reentrant; one caller at a time.
  template <class F>
  void run(std::size_t n, F& fn) {
    run_erased(
        n, [](void* f, std::size_t t, int th) { (*static_cast<F*>(f))(t, th); }, &fn);
  }

 private:
  using Fn = void (*)(void*, std::size_t, int);
  void run_erased(std::size_t n, Fn fn, void* ctx);
  void worker(int index);
  /// Claims and runs tasks of `epoch` until none is left; returns how many it ran.
  std::uint32_t drain(std::uint32_t epoch, int thread);

  // The batch, on one cache line: next = (epoch << 32) | next task index, limit = (epoch << 32) | n.
  // Tagging n with its epoch keeps a late worker of an earlier batch from reading a newer, larger n
  // against the old counter.
  struct alignas(64) Job {
    std::atomic<std::uint64_t> next{0};
    std::atomic<std::uint64_t> limit{0};
    Fn fn = nullptr;
    void* ctx = nullptr;
  };
  int threads_;
  std::vector<std::thread> workers_;
  Job job_;
  alignas(64) std::atomic<std::uint32_t> done_{0};  // tasks finished by workers in this epoch
  std::uint32_t epoch_ = 0;  // caller side only
  // Sleeping.
  std::mutex m_;
  std::condition_variable cv_;
  std::atomic<int> sleepers_{0};
  std::atomic<bool> stop_{false};
};

}  // namespace gmapp::exec::detail
