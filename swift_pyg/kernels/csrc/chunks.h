// Fixed chunks of a parallel loop (swift_pyg.kernels), for backward passes that sum per-chunk partial gradients:
// one chunk per thread (at most one per item) with fixed bounds, so that the sums do not depend on scheduling.
#pragma once
#include <ATen/Parallel.h>
#include <algorithm>

inline int64_t chunk_count(int64_t items) {
  return std::max<int64_t>(1, std::min<int64_t>(at::get_num_threads(), items));
}

// fn(chunk, begin, end) for each of `chunks` chunks of the items [0, items), in parallel.
template <typename F>
void for_each_chunk(int64_t chunks, int64_t items, const F& fn) {
  at::parallel_for(0, chunks, 1, [&](int64_t first, int64_t last) {
    for (int64_t c = first; c < last; ++c) fn(c, items * c / chunks, items * (c + 1) / chunks);
  });
}
