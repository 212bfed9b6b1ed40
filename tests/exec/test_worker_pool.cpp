// The force engine's fork/join pool: every task runs exactly once, on a valid thread, across many
// batches, including after the workers have gone to sleep.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "worker_pool.hpp"

namespace gmapp::exec::detail {
namespace {

TEST(WorkerPool, EveryTaskOnceAcrossManyBatches) {
  for (int threads : {1, 2, 3}) {
    WorkerPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    for (std::size_t n : {0u, 1u, 2u, 3u, 7u, 11u, 100u}) {
      for (int rep = 0; rep < 200; ++rep) {
        std::vector<std::atomic<int>> hits(n);
        std::atomic<int> bad_thread{0};
        auto fn = [&](std::size_t t, int th) {
          hits[t].fetch_add(1);
          if (th < 0 || th >= threads) bad_thread.fetch_add(1);
        };
        pool.run(n, fn);
        for (std::size_t t = 0; t < n; ++t) ASSERT_EQ(hits[t].load(), 1) << "threads " << threads << " n " << n;
        ASSERT_EQ(bad_thread.load(), 0);
      }
    }
  }
}

// Batches of changing sizes back to back: a worker late from a small batch must not take a task
// of the next, larger one against the old counter (each task runs exactly once).
TEST(WorkerPool, ChangingBatchSizes) {
  WorkerPool pool(2);
  std::vector<std::atomic<int>> hits(64);
  for (int rep = 0; rep < 20000; ++rep) {
    const std::size_t n = (rep % 2 == 0) ? 2 : 5 + static_cast<std::size_t>(rep % 50);
    for (std::size_t t = 0; t < n; ++t) hits[t].store(0);
    auto fn = [&](std::size_t t, int) { hits[t].fetch_add(1); };
    pool.run(n, fn);
    for (std::size_t t = 0; t < n; ++t) ASSERT_EQ(hits[t].load(), 1) << "rep " << rep << " task " << t;
  }
}

TEST(WorkerPool, WorksAfterWorkersSleep) {
  WorkerPool pool(2);
  for (int rep = 0; rep < 5; ++rep) {
    std::this_thread::sleep_for(std::chrono::milliseconds(3));  // past the spin window
    std::vector<int> out(16, 0);
    auto fn = [&](std::size_t t, int) { out[t] = static_cast<int>(t) * 2; };
    pool.run(out.size(), fn);
    for (std::size_t t = 0; t < out.size(); ++t) EXPECT_EQ(out[t], static_cast<int>(t) * 2);
  }
}

TEST(WorkerPool, UsesTheSecondThread) {
  WorkerPool pool(2);
  std::atomic<int> on_worker{0};
  for (int rep = 0; rep < 200 && on_worker.load() == 0; ++rep) {
    auto fn = [&](std::size_t, int th) {
      if (th == 1) on_worker.fetch_add(1);
      std::this_thread::sleep_for(std::chrono::microseconds(200));  // give the worker time to claim
    };
    pool.run(2, fn);
  }
  EXPECT_GT(on_worker.load(), 0) << "the worker never took a block";
}

}  // namespace
}  // namespace gmapp::exec::detail
