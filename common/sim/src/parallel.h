#pragma once
// Internal: run fn(row) for rows [0, rows) on `threads` threads. Rows must be independent;
// each row is computed by exactly one thread, so results never depend on scheduling.
#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace terrain {
namespace sim {

inline int DefaultThreads() { return static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }

template <typename Fn>
void ParallelRows(int rows, int threads, const Fn& fn) {
  if (threads <= 1 || rows < 2) {
    for (int r = 0; r < rows; ++r) fn(r);
    return;
  }
  std::atomic<int> next{0};
  auto work = [&]() {
    for (int r = next.fetch_add(1); r < rows; r = next.fetch_add(1)) fn(r);
  };
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  for (int t = 0; t < threads - 1; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
}

}  // namespace sim
}  // namespace terrain
