// Multi-head attention over short key sequences, fused (swift_pyg.nn.attention): for each key row b and head h,
// out[queries of b, h] = softmax(q[queries of b, h] k[b, :, h]^T * scale, masked keys excluded) v[b, :, h], with
// q, k, v and out in the [rows, L, heads * head_dim] layout of the projections (no transposes). The queries of key
// row b are its query row b, or with `rows` (offsets [B + 1]) the query rows rows[b] .. rows[b + 1] - 1: the
// agents of scene b attending to the scene's keys, which are then read once per scene instead of gathered per
// agent, and whose gradients are summed per scene in place. SWIFT attends over 6-80 keys with 16 channels per
// head; at these sizes PyTorch's CPU flash-attention kernel runs at a few GFLOP/s. Each (key row, head) runs as
// small matrix products over blocks of its queries (multiply_add); the keys are padded to a multiple of 16
// (probabilities 0) so that the softmax loops have no scalar remainder. The backward pass reads the saved
// probabilities.
#include <ATen/ATen.h>  // not torch/extension.h: ATen alone compiles in a fraction of the time
#include <ATen/Parallel.h>
#include <algorithm>
#include <cmath>
#include <type_traits>
#include <vector>
#ifdef __AVX512F__
#include <immintrin.h>
#endif

#define R __restrict__
#define SIMD _Pragma("omp simd")

namespace {

// B: key rows; Lkp: the keys padded to a multiple of 16; D: channels of all heads (the row stride); Dh: per head.
struct Sizes { int64_t B, Lq, Lk, Lkp, D, H, Dh; };

inline int64_t padded(int64_t keys) { return (keys + 15) / 16 * 16; }

Sizes sizes(const at::Tensor& q, const at::Tensor& k, int64_t heads) {
  const int64_t Lk = k.size(1);
  return {k.size(0), q.size(1), Lk, padded(Lk), q.size(2), heads, q.size(2) / heads};
}

// The sizes of key row b: its keys up to the last kept one (a scene's keys padded to the largest scene's are kept
// as a prefix), so that its work follows its own keys.
inline Sizes row_sizes(const Sizes& s, const uint8_t* keep, int64_t b) {
  Sizes r = s;
  if (keep) {
    r.Lk = 0;
    for (int64_t j = s.Lk; j > 0; --j)
      if (keep[b * s.Lk + j - 1]) { r.Lk = j; break; }
    r.Lkp = padded(r.Lk);
  }
  return r;
}

// The query rows of each key row, as offsets [B + 1]: `rows_` (int64, checked: 0 first, the query rows last,
// non-decreasing), or key row b's own query row b where it is empty.
std::vector<int64_t> query_offsets(const at::Tensor& rows_, int64_t key_rows, int64_t query_rows) {
  std::vector<int64_t> offsets(key_rows + 1);
  if (!rows_.numel()) {
    TORCH_CHECK(key_rows == query_rows, "attention: without rows, q and k must have as many rows, got ", query_rows,
                " and ", key_rows);
    for (int64_t b = 0; b <= key_rows; ++b) offsets[b] = b;
    return offsets;
  }
  TORCH_CHECK(rows_.scalar_type() == at::kLong && rows_.dim() == 1 && rows_.numel() == key_rows + 1,
              "attention: rows must be int64 offsets [key rows + 1] = [", key_rows + 1, "], got ", rows_.sizes());
  const auto rows = rows_.contiguous();
  std::copy(rows.data_ptr<int64_t>(), rows.data_ptr<int64_t>() + key_rows + 1, offsets.begin());
  TORCH_CHECK(offsets[0] == 0 && offsets[key_rows] == query_rows, "attention: rows must run from 0 to the ",
              query_rows, " query rows, got ", offsets[0], " to ", offsets[key_rows]);
  for (int64_t b = 0; b < key_rows; ++b)
    TORCH_CHECK(offsets[b] <= offsets[b + 1], "attention: rows must not decrease, at key row ", b);
  return offsets;
}

// Query rows per block of the products: at least one, up to 32 queries (a block's scores stay in cache).
inline int64_t block_rows(int64_t Lq) { return std::max<int64_t>(1, 32 / std::max<int64_t>(1, Lq)); }

// fn(thread buffer, b, h) for every key row b and head h, the pairs in parallel; each pair writes its own queries'
// head slice and its own key row's head slice only.
template <typename T, typename F>
void for_each_pair(const Sizes& s, int64_t buffer_size, const F& fn) {
  at::parallel_for(0, s.B * s.H, 1, [&](int64_t first, int64_t last) {
    std::vector<T> buffer(buffer_size);
    for (int64_t i = first; i < last; ++i) fn(buffer.data(), i / s.H, i % s.H);
  });
}

// One head's [Lk, Dh] keys or values (rows D apart) transposed into out [Dh, Lkp], zero-padded.
template <typename T>
inline void transpose_head(const T* R x, const Sizes& s, T* R out) {
  std::fill(out, out + s.Dh * s.Lkp, T(0));
  for (int64_t j = 0; j < s.Lk; ++j)
    for (int64_t d = 0; d < s.Dh; ++d) out[d * s.Lkp + j] = x[j * s.D + d];
}

#ifdef __AVX512F__
// multiply_add on RB rows and the 16 columns from c of out, in float32: the RB accumulators stay in registers over
// the whole inner loop (one load of b's row per step for all RB rows), where the generic loop loads and stores an
// out row for every multiply-add. The same products summed in the same order.
template <int RB>
inline void multiply_add_lanes(const float* R a, int64_t ar, int64_t ak, const float* R b, int64_t bk, int64_t c,
                               int64_t inner, float* R out, int64_t os) {
  __m512 acc[RB];
  for (int r = 0; r < RB; ++r) acc[r] = _mm512_loadu_ps(out + r * os + c);
  for (int64_t k = 0; k < inner; ++k) {
    const __m512 bk_row = _mm512_loadu_ps(b + k * bk + c);
    for (int r = 0; r < RB; ++r) acc[r] = _mm512_fmadd_ps(_mm512_set1_ps(a[r * ar + k * ak]), bk_row, acc[r]);
  }
  for (int r = 0; r < RB; ++r) _mm512_storeu_ps(out + r * os + c, acc[r]);
}

// multiply_add_lanes over the rows from `first` in whole blocks of RB, every vector of columns; returns the first
// row left.
template <int RB>
inline int64_t multiply_add_blocks(const float* R a, int64_t ar, int64_t ak, const float* R b, int64_t bk,
                                   int64_t first, int64_t rows, int64_t cols, int64_t inner, float* R out, int64_t os) {
  int64_t r = first;
  for (; r + RB <= rows; r += RB)
    for (int64_t c = 0; c < cols; c += 16)
      multiply_add_lanes<RB>(a + r * ar, ar, ak, b, bk, c, inner, out + r * os, os);
  return r;
}
#endif

// out[r, c] += sum_k a[r * ar + k * ak] b[k * bk + c] for r < rows, c < cols, k < inner (out rows `os` apart):
// each of the head's small products. In float32 on AVX-512 with whole vectors of columns, in register blocks of
// 8, 4 and 1 rows (multiply_add_lanes); otherwise looped k, r, c so that consecutive multiply-adds go to different
// rows.
template <typename T>
inline void multiply_add(const T* R a, int64_t ar, int64_t ak, const T* R b, int64_t bk, int64_t rows, int64_t cols,
                         int64_t inner, T* R out, int64_t os) {
#ifdef __AVX512F__
  if constexpr (std::is_same_v<T, float>) {
    if (cols % 16 == 0) {
      int64_t r = multiply_add_blocks<8>(a, ar, ak, b, bk, 0, rows, cols, inner, out, os);
      r = multiply_add_blocks<4>(a, ar, ak, b, bk, r, rows, cols, inner, out, os);
      multiply_add_blocks<1>(a, ar, ak, b, bk, r, rows, cols, inner, out, os);
      return;
    }
  }
#endif
  for (int64_t k = 0; k < inner; ++k) {
    const T* R bk_row = b + k * bk;
    for (int64_t r = 0; r < rows; ++r) {
      const T ark = a[r * ar + k * ak]; T* R o = out + r * os;
      SIMD for (int64_t c = 0; c < cols; ++c) o[c] += ark * bk_row[c];
    }
  }
}

// scores [Lq, Lkp] = a [Lq, Dh] (rows D apart) xt [Dh, Lkp].
template <typename T>
inline void scores(const T* R a, const T* R xt, const Sizes& s, T* R out) {
  std::fill(out, out + s.Lq * s.Lkp, T(0));
  multiply_add(a, s.D, 1, xt, s.Lkp, s.Lq, s.Lkp, s.Dh, out, s.Lkp);
}

// out [Lq, Dh] (rows D apart) = w [Lq, Lkp] x [Lk, Dh] (rows D apart).
template <typename T>
inline void mix(const T* R w, const T* R x, const Sizes& s, T* R out) {
  for (int64_t i = 0; i < s.Lq; ++i) std::fill(out + i * s.D, out + i * s.D + s.Dh, T(0));
  multiply_add(w, s.Lkp, 1, x, s.D, s.Lq, s.Dh, s.Lk, out, s.D);
}

// out [Lk, Dh] (rows D apart) += w [Lq, Lkp]^T x [Lq, Dh] (rows D apart).
template <typename T>
inline void mix_transposed(const T* R w, const T* R x, const Sizes& s, T* R out) {
  multiply_add(w, 1, s.Lkp, x, s.D, s.Lk, s.Dh, s.Lq, out, s.D);
}

// Key row b's sizes for the query rows [n, end) of a block: Lq counts all their queries.
inline Sizes block_sizes(const Sizes& r, int64_t n, int64_t end) {
  Sizes t = r;
  t.Lq = (end - n) * r.Lq;
  return t;
}

// The start of key row b's head h probabilities in `prob` [query rows, H, Lq, Lkp]: its query rows' block, head
// after head, each head's [queries, Lkp of the row] rows Lkp of the row apart; the backward pass reads the same.
inline int64_t prob_offset(const Sizes& s, const Sizes& r, const std::vector<int64_t>& rows, int64_t b, int64_t h) {
  return rows[b] * s.H * s.Lq * s.Lkp + h * (rows[b + 1] - rows[b]) * s.Lq * r.Lkp;
}

}  // namespace

// q [Nq, Lq, D], k, v [B, Lk, D], keep [B, Lk] uint8 (empty: every key), rows [B + 1] int64 (empty: Nq = B, one
// query row per key row) -> {out [Nq, Lq, D], prob [Nq, H, Lq, Lkp]} (laid out by prob_offset). A query whose keys
// are all masked gets zeros.
std::vector<at::Tensor> attention_forward(at::Tensor q_, at::Tensor k_, at::Tensor v_, at::Tensor keep_,
                                          at::Tensor rows_, int64_t heads, double scale) {
  const Sizes s = sizes(q_, k_, heads);
  const auto rows = query_offsets(rows_, s.B, q_.size(0));
  auto out = at::empty_like(q_);
  auto prob = at::empty({q_.size(0), s.H, s.Lq, s.Lkp}, q_.options());
  const int64_t block = block_rows(s.Lq);
  AT_DISPATCH_FLOATING_TYPES(q_.scalar_type(), "attention_forward", [&] {
    const scalar_t* q = q_.data_ptr<scalar_t>(); const scalar_t* k = k_.data_ptr<scalar_t>();
    const scalar_t* v = v_.data_ptr<scalar_t>();
    const uint8_t* keep = keep_.numel() ? keep_.data_ptr<uint8_t>() : nullptr;
    scalar_t* o = out.data_ptr<scalar_t>(); scalar_t* p = prob.data_ptr<scalar_t>();
    // Masked and padding keys get a score of -1e30, not -inf: the library is built with -ffast-math, which
    // assumes finite values; exp(-1e30 - max) is exactly 0 all the same.
    const scalar_t excluded = -1e30, sc = scale;
    for_each_pair<scalar_t>(s, s.Dh * s.Lkp + s.Lkp, [&](scalar_t* buffer, int64_t b, int64_t h) {
      scalar_t* R kt = buffer; scalar_t* R bias = kt + s.Dh * s.Lkp;  // 0 for a key, else `excluded`
      const Sizes r = row_sizes(s, keep, b);
      int64_t keys_kept = 0;
      for (int64_t j = 0; j < r.Lkp; ++j) {
        const bool kept = j < r.Lk && (!keep || keep[b * s.Lk + j]);
        bias[j] = kept ? scalar_t(0) : excluded;
        keys_kept += kept;
      }
      scalar_t* R pb = p + prob_offset(s, r, rows, b, h);
      const int64_t keys = b * s.Lk * s.D + h * s.Dh;
      if (keys_kept) transpose_head(k + keys, r, kt);
      for (int64_t n = rows[b]; n < rows[b + 1]; n += block) {
        const Sizes t = block_sizes(r, n, std::min(n + block, rows[b + 1]));
        const int64_t queries = n * s.Lq * s.D + h * s.Dh;
        scalar_t* R ph = pb + (n - rows[b]) * s.Lq * r.Lkp;
        if (!keys_kept) {  // every key masked: zeros
          for (int64_t i = 0; i < t.Lq; ++i) std::fill(o + queries + i * s.D, o + queries + i * s.D + s.Dh, 0);
          std::fill(ph, ph + t.Lq * r.Lkp, scalar_t(0));
          continue;
        }
        scores(q + queries, kt, t, ph);
        for (int64_t i = 0; i < t.Lq; ++i) {  // softmax of each query's scores
          scalar_t* R pi = ph + i * r.Lkp;
          scalar_t top = excluded;
          _Pragma("omp simd reduction(max:top)") for (int64_t j = 0; j < r.Lkp; ++j) {
            pi[j] = pi[j] * sc + bias[j];
            top = pi[j] > top ? pi[j] : top;
          }
          scalar_t total = 0;
          _Pragma("omp simd reduction(+:total)") for (int64_t j = 0; j < r.Lkp; ++j) {
            pi[j] = std::exp(pi[j] - top);
            total += pi[j];
          }
          const scalar_t inverse = scalar_t(1) / total;
          SIMD for (int64_t j = 0; j < r.Lkp; ++j) pi[j] *= inverse;
        }
        mix(ph, v + keys, t, o + queries);
      }
    });
  });
  return {out, prob};
}

// {grad q, grad k, grad v}: dv = P^T dO, dS = P (dO v^T - rowsum(P dO v^T)), dq = dS k scale, dk = dS^T q scale;
// with `rows`, dk and dv summed over each key row's query rows.
std::vector<at::Tensor> attention_backward(at::Tensor q_, at::Tensor k_, at::Tensor v_, at::Tensor keep_,
                                           at::Tensor rows_, at::Tensor prob_, at::Tensor grad_, int64_t heads,
                                           double scale) {
  const Sizes s = sizes(q_, k_, heads);
  const auto rows = query_offsets(rows_, s.B, q_.size(0));
  auto gq_ = at::empty_like(q_), gk_ = at::zeros_like(k_), gv_ = at::zeros_like(v_);
  const int64_t block = block_rows(s.Lq);
  AT_DISPATCH_FLOATING_TYPES(q_.scalar_type(), "attention_backward", [&] {
    const scalar_t* q = q_.data_ptr<scalar_t>(); const scalar_t* k = k_.data_ptr<scalar_t>();
    const scalar_t* v = v_.data_ptr<scalar_t>(); const scalar_t* p = prob_.data_ptr<scalar_t>();
    const scalar_t* go = grad_.data_ptr<scalar_t>();
    const uint8_t* keep = keep_.numel() ? keep_.data_ptr<uint8_t>() : nullptr;
    scalar_t* gq = gq_.data_ptr<scalar_t>(); scalar_t* gk = gk_.data_ptr<scalar_t>();
    scalar_t* gv = gv_.data_ptr<scalar_t>();
    const scalar_t sc = scale;
    for_each_pair<scalar_t>(s, s.Dh * s.Lkp + block * s.Lq * s.Lkp, [&](scalar_t* buffer, int64_t b, int64_t h) {
      scalar_t* R vt = buffer; scalar_t* R ds = vt + s.Dh * s.Lkp;
      const Sizes r = row_sizes(s, keep, b);
      const scalar_t* R pb = p + prob_offset(s, r, rows, b, h);
      const int64_t keys = b * s.Lk * s.D + h * s.Dh;
      transpose_head(v + keys, r, vt);
      for (int64_t n = rows[b]; n < rows[b + 1]; n += block) {
        const Sizes t = block_sizes(r, n, std::min(n + block, rows[b + 1]));
        const int64_t queries = n * s.Lq * s.D + h * s.Dh;
        const scalar_t* R ph = pb + (n - rows[b]) * s.Lq * r.Lkp;
        scores(go + queries, vt, t, ds);  // dP = dO v^T
        for (int64_t i = 0; i < t.Lq; ++i) {  // dS = P (dP - rowsum(P dP)) scale
          const scalar_t* R pi = ph + i * r.Lkp; scalar_t* R di = ds + i * r.Lkp;
          scalar_t rowdot = 0;
          _Pragma("omp simd reduction(+:rowdot)") for (int64_t j = 0; j < r.Lkp; ++j) rowdot += di[j] * pi[j];
          SIMD for (int64_t j = 0; j < r.Lkp; ++j) di[j] = pi[j] * (di[j] - rowdot) * sc;
        }
        mix(ds, k + keys, t, gq + queries);
        mix_transposed(ds, q + queries, t, gk + keys);
        mix_transposed(ph, go + queries, t, gv + keys);
      }
    });
  });
  return {gq_, gk_, gv_};
}
