// What the kernels of swift_pyg.kernels share: fixed chunks for per-chunk partial sums, and the row stride of the
// [Bt, L, X] views they read and write.
#pragma once
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <algorithm>

// Chunks of a parallel loop for backward passes that sum per-chunk partial gradients: one chunk per thread (at
// most one per item) with fixed bounds, so that the sums do not depend on scheduling.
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

// The row stride of t [Bt, L, X] (rows b * L + l), checked: its last dimension contiguous, its rows evenly spaced
// (a contiguous tensor, or a slice of the last dimension of one). `what` names it in the error.
inline int64_t row_stride(const at::Tensor& t, const char* what) {
  TORCH_CHECK(t.dim() == 3 && t.stride(2) == 1 && t.stride(0) == t.size(1) * t.stride(1), what,
              " must be [Bt, L, X] with contiguous rows evenly spaced, got strides ", t.strides());
  return t.stride(1);
}
