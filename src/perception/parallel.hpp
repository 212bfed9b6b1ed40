// The CPU pipeline's threads: the worker pool (none for one thread) and how many there are. Private
// to the library.
#pragma once

#include <cstddef>

#include "../exec/worker_pool.hpp"

namespace gmapp::perception::detail {

struct Threads {
  exec::detail::WorkerPool* pool = nullptr;  ///< null: the caller alone
  int count = 1;

  /// Runs f(t) for t in [0, count): on the pool's threads, or inline without a pool.
  template <class F>
  void each(F&& f) const {
    if (!pool || count == 1) {
      for (int t = 0; t < count; ++t) f(t);
      return;
    }
    auto g = [&](std::size_t t, int) { f(static_cast<int>(t)); };
    pool->run(static_cast<std::size_t>(count), g);
  }
};

}  // namespace gmapp::perception::detail
