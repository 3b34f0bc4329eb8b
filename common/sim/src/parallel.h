#pragma once
// Internal: the simulator's row loops over terrain::ParallelFor (terrain/core/parallel.h).
#include "terrain/core/parallel.h"

namespace terrain {
namespace sim {

inline int DefaultThreads() { return HardwareThreads(); }

// fn(row) for rows [0, rows) on `threads` threads; rows must be independent.
template <typename Fn>
void ParallelRows(int rows, int threads, const Fn& fn) {
  ParallelFor(static_cast<size_t>(std::max(0, rows)), threads, [&](size_t r) { fn(static_cast<int>(r)); });
}

}  // namespace sim
}  // namespace terrain
