// Multi-head attention over short key sequences, fused (swift_pyg.nn.attention): for each batch row b and
// head h, out[b, :, h] = softmax(q[b, :, h] k[b, :, h]^T * scale, masked keys excluded) v[b, :, h], with q, k, v
// and out in the [B, L, heads * head_dim] layout of the projections (no transposes). SWIFT attends over 6-30
// keys with 16 channels per head; at these sizes PyTorch's CPU flash-attention kernel runs at a few GFLOP/s.
// Each head runs as small matrix products over all of its queries (multiply_add); the keys are padded to a
// multiple of 16 (probabilities 0) so that the softmax loops have no scalar remainder. The backward pass reads
// the saved probabilities.
#include <ATen/ATen.h>  // not torch/extension.h: ATen alone compiles in a fraction of the time
#include <ATen/Parallel.h>
#include <algorithm>
#include <cmath>
#include <vector>

#define R __restrict__
#define SIMD _Pragma("omp simd")

namespace {

// Lkp: the keys padded to a multiple of 16; D: channels of all heads (the row stride); Dh: per head.
struct Sizes { int64_t B, Lq, Lk, Lkp, D, H, Dh; };

inline int64_t padded(int64_t keys) { return (keys + 15) / 16 * 16; }

Sizes sizes(const at::Tensor& q, const at::Tensor& k, int64_t heads) {
  const int64_t Lk = k.size(1);
  return {q.size(0), q.size(1), Lk, padded(Lk), q.size(2), heads, q.size(2) / heads};
}

// The sizes of batch row b: its keys up to the last kept one (a scene's keys padded to the largest scene's are
// kept as a prefix), so that a row's work follows its own keys. Its probabilities lie at the start of the row's
// [H, Lq, Lkp] block of `prob`, rows Lkp of the row apart; the backward pass takes the same sizes.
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

// One head's [Lk, Dh] keys or values (rows D apart) transposed into out [Dh, Lkp], zero-padded.
template <typename T>
inline void transpose_head(const T* R x, const Sizes& s, T* R out) {
  std::fill(out, out + s.Dh * s.Lkp, T(0));
  for (int64_t j = 0; j < s.Lk; ++j)
    for (int64_t d = 0; d < s.Dh; ++d) out[d * s.Lkp + j] = x[j * s.D + d];
}

// out[r, c] += sum_k a[r * ar + k * ak] b[k * bk + c] for r < rows, c < cols, k < inner (out rows `os` apart):
// each of the head's small products, looped k, r, c so that consecutive multiply-adds go to different rows.
template <typename T>
inline void multiply_add(const T* R a, int64_t ar, int64_t ak, const T* R b, int64_t bk, int64_t rows, int64_t cols,
                         int64_t inner, T* R out, int64_t os) {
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

}  // namespace

// q [B, Lq, D], k, v [B, Lk, D], keep [B, Lk] uint8 (empty: every key) -> {out [B, Lq, D], prob [B, H, Lq, Lkp]}
// (each row's probabilities laid out by row_sizes). A query whose keys are all masked gets zeros.
std::vector<at::Tensor> attention_forward(at::Tensor q_, at::Tensor k_, at::Tensor v_, at::Tensor keep_,
                                          int64_t heads, double scale) {
  const Sizes s = sizes(q_, k_, heads);
  auto out = at::empty_like(q_);
  auto prob = at::empty({s.B, s.H, s.Lq, s.Lkp}, q_.options());
  AT_DISPATCH_FLOATING_TYPES(q_.scalar_type(), "attention_forward", [&] {
    const scalar_t* q = q_.data_ptr<scalar_t>(); const scalar_t* k = k_.data_ptr<scalar_t>();
    const scalar_t* v = v_.data_ptr<scalar_t>();
    const uint8_t* keep = keep_.numel() ? keep_.data_ptr<uint8_t>() : nullptr;
    scalar_t* o = out.data_ptr<scalar_t>(); scalar_t* p = prob.data_ptr<scalar_t>();
    // Masked and padding keys get a score of -1e30, not -inf: the library is built with -ffast-math, which
    // assumes finite values; exp(-1e30 - max) is exactly 0 all the same.
    const scalar_t excluded = -1e30, sc = scale;
    at::parallel_for(0, s.B, 1, [&](int64_t begin, int64_t end) {
      std::vector<scalar_t> buffer(s.Dh * s.Lkp + s.Lkp);
      scalar_t* R kt = buffer.data(); scalar_t* R bias = kt + s.Dh * s.Lkp;  // 0 for a key, else `excluded`
      for (int64_t b = begin; b < end; ++b) {
        const Sizes r = row_sizes(s, keep, b);
        int64_t keys_kept = 0;
        for (int64_t j = 0; j < r.Lkp; ++j) {
          const bool kept = j < r.Lk && (!keep || keep[b * s.Lk + j]);
          bias[j] = kept ? scalar_t(0) : excluded;
          keys_kept += kept;
        }
        if (keys_kept == 0) {  // every key masked: zeros
          std::fill(o + b * s.Lq * s.D, o + (b + 1) * s.Lq * s.D, scalar_t(0));
          std::fill(p + b * s.H * s.Lq * s.Lkp, p + (b + 1) * s.H * s.Lq * s.Lkp, scalar_t(0));
          continue;
        }
        for (int64_t h = 0; h < s.H; ++h) {
          const int64_t queries = b * s.Lq * s.D + h * s.Dh, keys = b * s.Lk * s.D + h * s.Dh;
          scalar_t* R ph = p + b * s.H * s.Lq * s.Lkp + h * s.Lq * r.Lkp;
          transpose_head(k + keys, r, kt);
          scores(q + queries, kt, r, ph);
          for (int64_t i = 0; i < s.Lq; ++i) {  // softmax of each query's scores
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
          mix(ph, v + keys, r, o + queries);
        }
      }
    });
  });
  return {out, prob};
}

// {grad q, grad k, grad v}: dv = P^T dO, dS = P (dO v^T - rowsum(P dO v^T)), dq = dS k scale, dk = dS^T q scale.
std::vector<at::Tensor> attention_backward(at::Tensor q_, at::Tensor k_, at::Tensor v_, at::Tensor keep_,
                                           at::Tensor prob_, at::Tensor grad_, int64_t heads, double scale) {
  const Sizes s = sizes(q_, k_, heads);
  auto gq_ = at::empty_like(q_), gk_ = at::zeros_like(k_), gv_ = at::zeros_like(v_);
  AT_DISPATCH_FLOATING_TYPES(q_.scalar_type(), "attention_backward", [&] {
    const scalar_t* q = q_.data_ptr<scalar_t>(); const scalar_t* k = k_.data_ptr<scalar_t>();
    const scalar_t* v = v_.data_ptr<scalar_t>(); const scalar_t* p = prob_.data_ptr<scalar_t>();
    const scalar_t* go = grad_.data_ptr<scalar_t>();
    const uint8_t* keep = keep_.numel() ? keep_.data_ptr<uint8_t>() : nullptr;
    scalar_t* gq = gq_.data_ptr<scalar_t>(); scalar_t* gk = gk_.data_ptr<scalar_t>();
    scalar_t* gv = gv_.data_ptr<scalar_t>();
    const scalar_t sc = scale;
    at::parallel_for(0, s.B, 1, [&](int64_t begin, int64_t end) {
      std::vector<scalar_t> buffer(s.Dh * s.Lkp + s.Lq * s.Lkp);
      scalar_t* R vt = buffer.data(); scalar_t* R ds = vt + s.Dh * s.Lkp;
      for (int64_t b = begin; b < end; ++b) {
        const Sizes r = row_sizes(s, keep, b);
        for (int64_t h = 0; h < s.H; ++h) {
          const int64_t queries = b * s.Lq * s.D + h * s.Dh, keys = b * s.Lk * s.D + h * s.Dh;
          const scalar_t* R ph = p + b * s.H * s.Lq * s.Lkp + h * s.Lq * r.Lkp;
          transpose_head(v + keys, r, vt);
          scores(go + queries, vt, r, ds);  // dP = dO v^T
          for (int64_t i = 0; i < s.Lq; ++i) {  // dS = P (dP - rowsum(P dP)) scale
            const scalar_t* R pi = ph + i * r.Lkp; scalar_t* R di = ds + i * r.Lkp;
            scalar_t rowdot = 0;
            _Pragma("omp simd reduction(+:rowdot)") for (int64_t j = 0; j < r.Lkp; ++j) rowdot += di[j] * pi[j];
            SIMD for (int64_t j = 0; j < r.Lkp; ++j) di[j] = pi[j] * (di[j] - rowdot) * sc;
          }
          mix(ds, k + keys, r, gq + queries);
          mix_transposed(ds, q + queries, r, gk + keys);
          mix_transposed(ph, go + queries, r, gv + keys);
        }
      }
    });
  });
  return {gq_, gk_, gv_};
}
