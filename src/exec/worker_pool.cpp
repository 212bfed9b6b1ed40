#include "worker_pool.hpp"

#include <chrono>

namespace gmapp::exec::detail {

namespace {
inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}
// How long an idle worker spins before it sleeps: long enough to catch the next step of a
// planning loop, short enough not to hold a core when the library is idle.
constexpr auto kSpin = std::chrono::microseconds(200);
}  // namespace

WorkerPool::WorkerPool(int threads) : threads_(threads < 1 ? 1 : threads) {
  for (int i = 1; i < threads_; ++i) workers_.emplace_back([this, i] { worker(i); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(m_);
    stop_.store(true);
  }
  cv_.notify_all();
  for (auto& t : workers_) t.join();
}

std::uint32_t WorkerPool::drain(std::uint32_t epoch, int thread) {
  std::uint32_t ran = 0;
  const std::uint64_t lim = job_.limit.load(std::memory_order_acquire);
  if (static_cast<std::uint32_t>(lim >> 32) != epoch) return ran;
  const std::uint32_t n = static_cast<std::uint32_t>(lim);
  std::uint64_t v = job_.next.load(std::memory_order_acquire);
  for (;;) {
    if (static_cast<std::uint32_t>(v >> 32) != epoch) return ran;
    if (static_cast<std::uint32_t>(v) >= n) return ran;
    if (!job_.next.compare_exchange_weak(v, v + 1, std::memory_order_acq_rel, std::memory_order_acquire)) continue;
    // The batch cannot change while a claimed task of it is unfinished, so fn and ctx are its own.
    job_.fn(job_.ctx, static_cast<std::size_t>(static_cast<std::uint32_t>(v)), thread);
    ++ran;
    v = job_.next.load(std::memory_order_acquire);
  }
}

void WorkerPool::run_erased(std::size_t n, Fn fn, void* ctx) {
  if (threads_ == 1 || n <= 1) {
    for (std::size_t t = 0; t < n; ++t) fn(ctx, t, 0);
    return;
  }
  ++epoch_;
  job_.fn = fn;
  job_.ctx = ctx;
  done_.store(0, std::memory_order_relaxed);
  job_.limit.store((static_cast<std::uint64_t>(epoch_) << 32) | static_cast<std::uint32_t>(n), std::memory_order_release);
  job_.next.store(static_cast<std::uint64_t>(epoch_) << 32, std::memory_order_seq_cst);
  if (sleepers_.load() > 0) {  // seq_cst, pairing with the worker's increment: no lost wake-up
    std::lock_guard<std::mutex> lock(m_);
    cv_.notify_all();
  }
  const std::uint32_t mine = drain(epoch_, 0);
  while (mine + done_.load(std::memory_order_acquire) < n) cpu_relax();
}

void WorkerPool::worker(int index) {
  std::uint32_t seen = 0;
  auto epoch_of = [this] { return static_cast<std::uint32_t>(job_.next.load(std::memory_order_acquire) >> 32); };
  for (;;) {
    auto until = std::chrono::steady_clock::now() + kSpin;
    std::uint32_t e = epoch_of();
    int polls = 0;
    while (e == seen && !stop_.load(std::memory_order_relaxed)) {
      cpu_relax();
      if (++polls == 256) {
        polls = 0;
        if (std::chrono::steady_clock::now() > until) {
          std::unique_lock<std::mutex> lock(m_);
          sleepers_.fetch_add(1);
          // seq_cst load: pairs with the caller's seq_cst store and sleepers_ check (no lost wake-up).
          cv_.wait(lock, [&] { return stop_.load() || static_cast<std::uint32_t>(job_.next.load() >> 32) != seen; });
          sleepers_.fetch_sub(1);
          until = std::chrono::steady_clock::now() + kSpin;
        }
      }
      e = epoch_of();
    }
    if (stop_.load()) return;
    seen = e;
    const std::uint32_t ran = drain(e, index);
    if (ran > 0) done_.fetch_add(ran, std::memory_order_acq_rel);
  }
}

}  // namespace gmapp::exec::detail
