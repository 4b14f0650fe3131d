// What the kernels of swift_pyg.kernels share: fixed chunks for per-chunk partial sums, the row stride of the
// [Bt, L, X] views they read and write, and a vectorised exp2 and sigmoid.
#pragma once
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <algorithm>
#include <cmath>
#include <type_traits>
#ifdef __AVX512F__
#include <immintrin.h>
#endif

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

#ifdef __AVX512F__
// 2^t in every lane: 2^k 2^f with k = round(t), f = t - k in [-1/2, 1/2] and 2^f a degree-6 polynomial (relative
// error 1e-7, float32 rounding); scalef makes it 0 below the normal range. Ten instructions inline, where libmvec's
// expf is a call that spills the calling loop's vector registers.
inline __m512 exp2_lanes(__m512 t) {
  const __m512 k = _mm512_roundscale_ps(t, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  const __m512 f = _mm512_sub_ps(t, k);
  __m512 p = _mm512_set1_ps(1.546973198e-4f);
  for (const float c : {1.340043217e-3f, 9.618025603e-3f, 5.550327214e-2f, 2.402265121e-1f, 6.931472067e-1f, 1.0f})
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(c));
  return _mm512_scalef_ps(p, k);
}
#endif

template <typename T> inline T sigmoid(T x) { return T(1) / (T(1) + std::exp(-x)); }

// out[i] = sigmoid(x[i]) for i < n; float32 on AVX-512 as 1 / (1 + 2^(-x log2 e)), the reciprocal refined by one
// Newton step (x below -87 clamped, where the result is below 1e-38).
template <typename T> inline void sigmoids(const T* __restrict__ x, int64_t n, T* __restrict__ out) {
  int64_t i = 0;
#ifdef __AVX512F__
  if constexpr (std::is_same_v<T, float>) {
    for (; i + 16 <= n; i += 16) {
      const __m512 t = _mm512_min_ps(_mm512_mul_ps(_mm512_loadu_ps(x + i), _mm512_set1_ps(-1.44269504088896341f)),
                                     _mm512_set1_ps(126.0f));
      const __m512 d = _mm512_add_ps(exp2_lanes(t), _mm512_set1_ps(1.0f)), r = _mm512_rcp14_ps(d);
      _mm512_storeu_ps(out + i, _mm512_mul_ps(r, _mm512_fnmadd_ps(d, r, _mm512_set1_ps(2.0f))));
    }
  }
#endif
  _Pragma("omp simd") for (int64_t j = i; j < n; ++j) out[j] = sigmoid(x[j]);
}
