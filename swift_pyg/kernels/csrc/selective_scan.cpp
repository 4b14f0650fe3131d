// Fused selective scan on the CPU (swift_pyg.kernels, used by swift_pyg.nn.mamba), with mamba_ssm's
// selective_scan_fn options fused in: delta = softplus(delta + delta_bias) (softplus optional), the gate
// y * SiLU(z) (optional), a step mask (masked steps leave the state unchanged and output zero), and the
// direction (reverse: the recurrence runs from the last step to the first, as a flipped sequence would).
// For each sequence one pass over time, the state in a thread-local buffer laid out [N][E] so that the
// innermost loops run over the E channels. B, C and z (and their gradients) may be row-strided views, as the
// columns of x_proj's output and the gate half of in_proj's are in swift_pyg.nn.fused.FusedMambaInner.
#include <ATen/ATen.h>  // not torch/extension.h: ATen alone compiles in a fraction of the time
#include <ATen/Parallel.h>
#include <cmath>
#include <type_traits>
#include <vector>

#include "common.h"

#define R __restrict__
// Vectorize without runtime alias checks: the loops run over E = 64 channels, about as many instructions
// as the checks and peeled remainders of an unannotated loop.
#define SIMD _Pragma("omp simd")

namespace {

template <typename T> inline T softplus(T x) { return x > T(20) ? x : std::log1p(std::exp(x)); }

// The step sizes of one row: softplus(delta + bias) or delta + bias, written to out [E].
template <typename T>
inline void step_sizes(const T* R raw, const T* R bias, bool use_softplus, int64_t E, T* R out) {
  if (use_softplus) {
    SIMD for (int64_t e = 0; e < E; ++e) out[e] = softplus(raw[e] + bias[e]);
  } else {
    SIMD for (int64_t e = 0; e < E; ++e) out[e] = raw[e] + bias[e];
  }
}

// dA[e] = exp(dt[e] A[e]) for e < E, A2 = A log2(e): the recurrence's decays, most of its arithmetic; float32 on
// AVX-512 as exp2_lanes(dt A2) (960 x 16 x 64 x 8, one thread, medians of an interleaved A/B against libmvec's
// expf: forward 5.6 -> 5.1 ms, backward 12.6 -> 12.1 ms).
template <typename T>
inline void exp_decays(const T* R dt, const T* R A, const T* R A2, int64_t E, T* R dA) {
  int64_t e = 0;
#ifdef __AVX512F__
  if constexpr (std::is_same_v<T, float>) {
    for (; e + 16 <= E; e += 16)
      _mm512_storeu_ps(dA + e, exp2_lanes(_mm512_mul_ps(_mm512_loadu_ps(dt + e), _mm512_loadu_ps(A2 + e))));
  }
#endif
  SIMD for (int64_t i = e; i < E; ++i) dA[i] = std::exp(dt[i] * A[i]);
}

// ldz, ldB, ldC: the row strides of z, B and C, and of their gradients; chunks: of the backward pass.
struct Shape { int64_t Bt, L, E, N, ldz, ldB, ldC, chunks; };

// u, delta, z, y [Bt, L, E]; At [N, E] (A transposed), At2 = At log2(e); B, C [Bt, L, N]; D, bias [E];
// mask [Bt, L].
template <typename T>
void scan_forward(const T* R u, const T* R delta, const T* R At, const T* R At2, const T* R B, const T* R C,
                  const T* R D, const T* R z, const T* R bias, const uint8_t* R mask, bool use_softplus, bool reverse,
                  T* R y, Shape s) {
  const int64_t L = s.L, E = s.E, N = s.N, ldz = s.ldz, ldB = s.ldB, ldC = s.ldC;
  at::parallel_for(0, s.Bt, 1, [&](int64_t begin, int64_t end) {
    std::vector<T> state(N * E), buffer(4 * E);
    T* R h = state.data(); T* R dt = buffer.data(); T* R du = dt + E; T* R dA = dt + 2 * E; T* R sg = dt + 3 * E;
    for (int64_t b = begin; b < end; ++b) {
      std::fill(state.begin(), state.end(), T(0));
      for (int64_t k = 0; k < L; ++k) {
        const int64_t row = b * L + (reverse ? L - 1 - k : k);
        T* R yt = y + row * E;
        if (!mask[row]) { std::fill(yt, yt + E, T(0)); continue; }
        const T* R ut = u + row * E;
        step_sizes(delta + row * E, bias, use_softplus, E, dt);
        SIMD for (int64_t e = 0; e < E; ++e) { du[e] = dt[e] * ut[e]; yt[e] = D[e] * ut[e]; }
        for (int64_t n = 0; n < N; ++n) {
          const T bn = B[row * ldB + n], cn = C[row * ldC + n];
          T* R hn = h + n * E;
          exp_decays(dt, At + n * E, At2 + n * E, E, dA);
          SIMD for (int64_t e = 0; e < E; ++e) {
            hn[e] = dA[e] * hn[e] + du[e] * bn;
            yt[e] += hn[e] * cn;
          }
        }
        if (z) {
          const T* R zt = z + row * ldz;
          sigmoids(zt, E, sg);
          SIMD for (int64_t e = 0; e < E; ++e) yt[e] *= zt[e] * sg[e];
        }
      }
    }
  });
}

// Gradients; gAt [chunks, N, E], gD and gbias [chunks, E] are per-chunk partial sums (common.h). The states and
// exp(delta A) are recomputed once per sequence and kept in thread-local buffers.
template <typename T>
void scan_backward(const T* R u, const T* R delta, const T* R At, const T* R At2, const T* R B, const T* R C,
                   const T* R D, const T* R z, const T* R bias, const uint8_t* R mask, bool use_softplus, bool reverse,
                   const T* R gy, T* R gu, T* R gdelta, T* R gAt, T* R gB, T* R gC, T* R gD, T* R gz, T* R gbias,
                   Shape s) {
  const int64_t L = s.L, E = s.E, N = s.N, ldz = s.ldz, ldB = s.ldB, ldC = s.ldC;
  for_each_chunk(s.chunks, s.Bt, [&](int64_t chunk, int64_t begin, int64_t end) {
    // By step k of the recurrence (time t = k, or L - 1 - k in reverse): states[k + 1] is the state after
    // step k (states[0] = 0), dts[k] its step sizes, dAs[k] its exp(delta A).
    std::vector<T> states((L + 1) * N * E), decays(L * N * E), dts(L * E), grad(N * E), buffer(8 * E);
    T* R hs = states.data(); T* R dAs = decays.data(); T* R g = grad.data();
    T* R du = buffer.data(); T* R gdu = du + E; T* R gd = du + 2 * E; T* R gyt = du + 3 * E; T* R yt = du + 4 * E;
    T* R sg = du + 5 * E; T* R x = du + 6 * E; T* R sx = du + 7 * E;
    T* R gAb = gAt + chunk * N * E; T* R gDb = gD + chunk * E; T* R gbb = gbias + chunk * E;
    for (int64_t b = begin; b < end; ++b) {
      std::fill(states.begin(), states.begin() + N * E, T(0));
      for (int64_t k = 0; k < L; ++k) {  // recompute the states
        const int64_t row = b * L + (reverse ? L - 1 - k : k);
        T* R next = hs + (k + 1) * N * E; const T* R prev = hs + k * N * E;
        if (!mask[row]) { std::copy(prev, prev + N * E, next); continue; }
        const T* R ut = u + row * E; T* R dt = dts.data() + k * E;
        // Bring in the rows the backward pass reads and writes: it walks the steps in reverse, which the
        // hardware prefetcher does not follow (measured here, 960 x 16 x 64 x 8 on one thread: the
        // backward in 14.6 instead of 18.7 ms).
        for (int64_t e = 0; e < E; e += 64 / sizeof(T)) {
          __builtin_prefetch(gy + row * E + e); __builtin_prefetch(gu + row * E + e, 1);
          __builtin_prefetch(gdelta + row * E + e, 1);
          if (z) { __builtin_prefetch(z + row * ldz + e); __builtin_prefetch(gz + row * ldz + e, 1); }
        }
        step_sizes(delta + row * E, bias, use_softplus, E, dt);
        SIMD for (int64_t e = 0; e < E; ++e) du[e] = dt[e] * ut[e];
        for (int64_t n = 0; n < N; ++n) {
          const T bn = B[row * ldB + n];
          const T* R hp = prev + n * E; T* R ht = next + n * E;
          T* R dA = dAs + (k * N + n) * E;
          exp_decays(dt, At + n * E, At2 + n * E, E, dA);
          SIMD for (int64_t e = 0; e < E; ++e) ht[e] = dA[e] * hp[e] + du[e] * bn;
        }
      }
      std::fill(grad.begin(), grad.end(), T(0));
      for (int64_t k = L - 1; k >= 0; --k) {
        const int64_t row = b * L + (reverse ? L - 1 - k : k);
        if (!mask[row]) {  // the state passed through; nothing here depends on the inputs
          std::fill(gu + row * E, gu + (row + 1) * E, T(0));
          std::fill(gdelta + row * E, gdelta + (row + 1) * E, T(0));
          if (z) std::fill(gz + row * ldz, gz + row * ldz + E, T(0));
          std::fill(gB + row * ldB, gB + row * ldB + N, T(0));
          std::fill(gC + row * ldC, gC + row * ldC + N, T(0));
          continue;
        }
        // Every per-step loop is branch-free so that it vectorizes (a conditional inside one kept exp scalar).
        const T* R ut = u + row * E; const T* R dt = dts.data() + k * E; const T* R gyr = gy + row * E;
        SIMD for (int64_t e = 0; e < E; ++e) { du[e] = dt[e] * ut[e]; gdu[e] = 0; gd[e] = 0; yt[e] = D[e] * ut[e]; }
        if (z) {  // through the gate SiLU(z)
          const T* R zt = z + row * ldz;
          sigmoids(zt, E, sg);
          SIMD for (int64_t e = 0; e < E; ++e) gyt[e] = gyr[e] * zt[e] * sg[e];
        } else {
          std::copy(gyr, gyr + E, gyt);
        }
        for (int64_t n = 0; n < N; ++n) {
          const T bn = B[row * ldB + n], cn = C[row * ldC + n];
          const T* R hp = hs + (k * N + n) * E; const T* R ht = hs + ((k + 1) * N + n) * E;
          const T* R An = At + n * E; T* R gn = g + n * E; T* R gAn = gAb + n * E;
          T gb = 0, gc = 0;
          _Pragma("omp simd reduction(+ : gb, gc)") for (int64_t e = 0; e < E; ++e) {
            gn[e] += gyt[e] * cn;                 // dL/dh_t
            gc += gyt[e] * ht[e];
            yt[e] += ht[e] * cn;
            gdu[e] += gn[e] * bn;
            gb += gn[e] * du[e];
          }
          const T* R dA = dAs + (k * N + n) * E;
          SIMD for (int64_t e = 0; e < E; ++e) {
            const T gdA = gn[e] * hp[e] * dA[e];  // through exp(delta A)
            gd[e] += gdA * An[e];
            gAn[e] += gdA * dt[e];
            gn[e] *= dA[e];                       // on to h_{t-1}
          }
          gB[row * ldB + n] = gb; gC[row * ldC + n] = gc;
        }
        T* R gdt = gdelta + row * E;
        SIMD for (int64_t e = 0; e < E; ++e) gdt[e] = gd[e] + gdu[e] * ut[e];
        if (use_softplus) {  // d softplus(x) / dx = sigmoid(x)
          const T* R raw = delta + row * E;
          SIMD for (int64_t e = 0; e < E; ++e) x[e] = raw[e] + bias[e];
          sigmoids(x, E, sx);
          SIMD for (int64_t e = 0; e < E; ++e) gdt[e] *= sx[e];
        }
        T* R gut = gu + row * E;
        SIMD for (int64_t e = 0; e < E; ++e) {
          gbb[e] += gdt[e];
          gut[e] = gdu[e] * dt[e] + gyt[e] * D[e];
          gDb[e] += gyt[e] * ut[e];
        }
        if (z) {  // d/dz of y * z sigmoid(z)
          const T* R zt = z + row * ldz; T* R gzt = gz + row * ldz;
          SIMD for (int64_t e = 0; e < E; ++e) gzt[e] = gyr[e] * yt[e] * sg[e] * (T(1) + zt[e] * (T(1) - sg[e]));
        }
      }
    }
  });
}

Shape shape_of(const at::Tensor& u, const at::Tensor& delta, const at::Tensor& A, const at::Tensor& B,
               const at::Tensor& C, const std::optional<at::Tensor>& z) {
  TORCH_CHECK(u.is_contiguous() && delta.is_contiguous(), "selective scan: u and delta must be contiguous");
  return {u.size(0), u.size(1), u.size(2), A.size(1), z ? row_stride(*z, "selective scan: z") : 0,
          row_stride(B, "selective scan: B"), row_stride(C, "selective scan: C"), chunk_count(u.size(0))};
}

}  // namespace

at::Tensor selective_scan_forward(at::Tensor u, at::Tensor delta, at::Tensor A, at::Tensor B,
                                     at::Tensor C, at::Tensor D, std::optional<at::Tensor> z,
                                     at::Tensor delta_bias, at::Tensor mask, bool delta_softplus, bool reverse) {
  auto y = at::empty_like(u);
  auto At = A.t().contiguous(), At2 = At * M_LOG2E;
  const Shape s = shape_of(u, delta, A, B, C, z);
  AT_DISPATCH_FLOATING_TYPES(u.scalar_type(), "selective_scan_forward", [&] {
    scan_forward<scalar_t>(u.data_ptr<scalar_t>(), delta.data_ptr<scalar_t>(), At.data_ptr<scalar_t>(),
                           At2.data_ptr<scalar_t>(), B.data_ptr<scalar_t>(), C.data_ptr<scalar_t>(),
                           D.data_ptr<scalar_t>(), z ? z->data_ptr<scalar_t>() : nullptr,
                           delta_bias.data_ptr<scalar_t>(), mask.data_ptr<uint8_t>(), delta_softplus, reverse,
                           y.data_ptr<scalar_t>(), s);
  });
  return y;
}

// Writes gB, gC and gz (with z), laid out as B, C and z; returns {gu, gdelta, gA, gD, gdelta_bias}.
std::vector<at::Tensor> selective_scan_backward(at::Tensor u, at::Tensor delta, at::Tensor A,
                                                   at::Tensor B, at::Tensor C, at::Tensor D,
                                                   std::optional<at::Tensor> z, at::Tensor delta_bias,
                                                   at::Tensor mask, bool delta_softplus, bool reverse,
                                                   at::Tensor gy, at::Tensor gB, at::Tensor gC,
                                                   std::optional<at::Tensor> gz) {
  const Shape s = shape_of(u, delta, A, B, C, z);
  TORCH_CHECK(gy.is_contiguous(), "selective scan backward: the output gradient must be contiguous");
  TORCH_CHECK(gB.strides() == B.strides() && gC.strides() == C.strides() &&
              (!z || (gz && gz->strides() == z->strides())),
              "selective scan backward: gB, gC and gz must be laid out as B, C and z");
  auto At = A.t().contiguous(), At2 = At * M_LOG2E;
  auto gu = at::empty_like(u), gdelta = at::empty_like(u);
  auto gAt = at::zeros({s.chunks, s.N, s.E}, u.options());
  auto gD = at::zeros({s.chunks, s.E}, u.options()), gbias = at::zeros({s.chunks, s.E}, u.options());
  AT_DISPATCH_FLOATING_TYPES(u.scalar_type(), "selective_scan_backward", [&] {
    scan_backward<scalar_t>(u.data_ptr<scalar_t>(), delta.data_ptr<scalar_t>(), At.data_ptr<scalar_t>(),
                            At2.data_ptr<scalar_t>(), B.data_ptr<scalar_t>(), C.data_ptr<scalar_t>(),
                            D.data_ptr<scalar_t>(), z ? z->data_ptr<scalar_t>() : nullptr,
                            delta_bias.data_ptr<scalar_t>(), mask.data_ptr<uint8_t>(), delta_softplus, reverse,
                            gy.data_ptr<scalar_t>(), gu.data_ptr<scalar_t>(), gdelta.data_ptr<scalar_t>(),
                            gAt.data_ptr<scalar_t>(), gB.data_ptr<scalar_t>(), gC.data_ptr<scalar_t>(),
                            gD.data_ptr<scalar_t>(), z ? gz->data_ptr<scalar_t>() : nullptr,
                            gbias.data_ptr<scalar_t>(), s);
  });
  return {gu, gdelta, gAt.sum(0).t(), gD.sum(0), gbias.sum(0)};
}
