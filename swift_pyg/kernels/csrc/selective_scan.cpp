// Fused selective scan on the CPU (swift_pyg.kernels, used by swift_pyg.nn.mamba), with mamba_ssm's
// selective_scan_fn options fused in: delta = softplus(delta + delta_bias) (softplus optional), the gate
// y * SiLU(z) (optional), a step mask (masked steps leave the state unchanged and output zero), and the
// direction (reverse: the recurrence runs from the last step to the first, as a flipped sequence would).
// For each sequence one pass over time, the state in a thread-local buffer laid out [N][E] so that the
// innermost loops run over the E channels; in float32 on AVX-512, with E in blocks of 16 channels and N of 4, 8 or
// 16, a block's states (or their gradients) stay in registers over the whole sequence instead (the *_lanes
// passes). B, C and z (and their gradients) may be row-strided views, as the columns of x_proj's output and the
// gate half of in_proj's are in swift_pyg.nn.fused.FusedMambaInner.
#include <ATen/ATen.h>  // not torch/extension.h: ATen alone compiles in a fraction of the time
#include <ATen/Parallel.h>
#include <cmath>
#include <type_traits>
#include <utility>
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

// The row of sequence b's step k of the recurrence: time k, or L - 1 - k in reverse.
inline int64_t row_at(int64_t b, int64_t k, int64_t L, bool reverse) { return b * L + (reverse ? L - 1 - k : k); }

// yt [E] *= SiLU(zt) = zt sigmoid(zt) (sg [E]: scratch).
template <typename T> inline void gate(const T* R zt, int64_t E, T* R sg, T* R yt) {
  sigmoids(zt, E, sg);
  SIMD for (int64_t e = 0; e < E; ++e) yt[e] *= zt[e] * sg[e];
}

// out [E] = d softplus(raw + bias) / d raw = sigmoid(raw + bias) (x [E]: scratch).
template <typename T> inline void softplus_slopes(const T* R raw, const T* R bias, int64_t E, T* R x, T* R out) {
  SIMD for (int64_t e = 0; e < E; ++e) x[e] = raw[e] + bias[e];
  sigmoids(x, E, out);
}

#ifdef __AVX512F__
// Whether the float32 register-blocked passes apply: the channels in whole blocks of 16 and a state size they are
// instantiated for.
inline bool in_lanes(const Shape& s) { return s.E % 16 == 0 && (s.N == 4 || s.N == 8 || s.N == 16); }

// fn(std::integral_constant<int, N>) for the state sizes of in_lanes: the state loops unrolled, the states of a
// block of 16 channels in registers.
template <typename F> inline void with_states(int64_t N, const F& fn) {
  if (N == 4) fn(std::integral_constant<int, 4>{});
  else if (N == 8) fn(std::integral_constant<int, 8>{});
  else fn(std::integral_constant<int, 16>{});
}

// One step of a block of 16 channels: its NS states h advanced by the step sizes dt and inputs ut (decays
// exp(dt A), At2 = A log2(e) transposed, rows E apart), and the ungated output D u + sum_n C_n h_n returned, the sum
// over the states in four partial sums. Where given, the decays are written to dA_out and the new states to h_out
// ([NS, 16] each), as the backward pass keeps them.
template <int NS>
inline __m512 advance_lanes(__m512* h, __m512 dt, __m512 ut, __m512 d, const float* R Bt, const float* R Ct,
                            const float* R At2, int64_t E, float* R dA_out, float* R h_out) {
  const __m512 du = _mm512_mul_ps(dt, ut);
  __m512 acc[4] = {_mm512_mul_ps(d, ut), _mm512_setzero_ps(), _mm512_setzero_ps(), _mm512_setzero_ps()};
  for (int n = 0; n < NS; ++n) {
    const __m512 dA = exp2_lanes(_mm512_mul_ps(dt, _mm512_loadu_ps(At2 + n * E)));
    if (dA_out) _mm512_storeu_ps(dA_out + n * 16, dA);
    h[n] = _mm512_fmadd_ps(dA, h[n], _mm512_mul_ps(du, _mm512_set1_ps(Bt[n])));
    if (h_out) _mm512_storeu_ps(h_out + n * 16, h[n]);
    acc[n % 4] = _mm512_fmadd_ps(h[n], _mm512_set1_ps(Ct[n]), acc[n % 4]);
  }
  return _mm512_add_ps(_mm512_add_ps(acc[0], acc[1]), _mm512_add_ps(acc[2], acc[3]));
}

// The forward pass of sequence b in float32, 16 channels at a time over the whole sequence with their NS states
// in registers (where the generic pass keeps them in memory), then the gate row by row. dts [L, E] and sg [E]:
// scratch. The same operations as scan_forward, the output sums over the states taken in four partial sums.
template <int NS>
void forward_sequence_lanes(const float* R u, const float* R delta, const float* R At2, const float* R B,
                            const float* R C, const float* R D, const float* R z, const float* R bias,
                            const uint8_t* R mask, bool use_softplus, bool reverse, float* R y, int64_t b,
                            const Shape& s, float* R dts, float* R sg) {
  const int64_t L = s.L, E = s.E;
  for (int64_t k = 0; k < L; ++k) {
    const int64_t row = row_at(b, k, L, reverse);
    if (mask[row]) step_sizes(delta + row * E, bias, use_softplus, E, dts + k * E);
  }
  for (int64_t e0 = 0; e0 < E; e0 += 16) {
    __m512 h[NS];
    for (int n = 0; n < NS; ++n) h[n] = _mm512_setzero_ps();
    const __m512 d = _mm512_loadu_ps(D + e0);
    for (int64_t k = 0; k < L; ++k) {
      const int64_t row = row_at(b, k, L, reverse);
      float* R yt = y + row * E + e0;
      if (!mask[row]) { _mm512_storeu_ps(yt, _mm512_setzero_ps()); continue; }
      const __m512 dt = _mm512_loadu_ps(dts + k * E + e0), ut = _mm512_loadu_ps(u + row * E + e0);
      _mm512_storeu_ps(yt, advance_lanes<NS>(h, dt, ut, d, B + row * s.ldB, C + row * s.ldC, At2 + e0, E, nullptr,
                                             nullptr));
    }
  }
  if (!z) return;
  for (int64_t row = b * L; row < (b + 1) * L; ++row)
    if (mask[row]) gate(z + row * s.ldz, E, sg, y + row * E);
}

// Per-thread scratch of backward_sequence_lanes: per step the step sizes, softplus derivatives and gate sigmoids
// [L, E] (and one row [E] of raw step sizes); per block of 16 channels the states [L + 1, NS, 16] and decays
// [L, NS, 16]; and the lane partial sums of the gradients of B and C [L, NS, 16], summed over the blocks of channels.
struct LaneScratch {
  std::vector<float> dts, sx, sgz, raw, hs, dAs, pB, pC;
  LaneScratch(const Shape& s)
      : dts(s.L * s.E), sx(s.L * s.E), sgz(s.L * s.E), raw(s.E), hs((s.L + 1) * s.N * 16), dAs(s.L * s.N * 16),
        pB(s.L * s.N * 16), pC(s.L * s.N * 16) {}
};

// The backward pass of sequence b in float32, 16 channels at a time with the NS states' gradients in registers:
// the states recomputed into scratch, then the reverse pass; the gradients of B and C summed over the channels as
// lane partial sums, reduced once per step. gAb, gDb, gbb: this chunk's partial sums (scan_backward).
template <int NS>
void backward_sequence_lanes(const float* R u, const float* R delta, const float* R At, const float* R At2,
                             const float* R B, const float* R C, const float* R D, const float* R z,
                             const float* R bias, const uint8_t* R mask, bool use_softplus, bool reverse,
                             const float* R gy, float* R gu, float* R gdelta, float* R gB, float* R gC, float* R gz,
                             float* R gAb, float* R gDb, float* R gbb, int64_t b, const Shape& s, LaneScratch& w) {
  const int64_t L = s.L, E = s.E;
  const __m512 zero = _mm512_setzero_ps(), one = _mm512_set1_ps(1.0f);
  for (int64_t k = 0; k < L; ++k) {
    const int64_t row = row_at(b, k, L, reverse);
    if (!mask[row]) continue;
    step_sizes(delta + row * E, bias, use_softplus, E, w.dts.data() + k * E);
    if (use_softplus) softplus_slopes(delta + row * E, bias, E, w.raw.data(), w.sx.data() + k * E);
    if (z) sigmoids(z + row * s.ldz, E, w.sgz.data() + k * E);
  }
  std::fill(w.pB.begin(), w.pB.end(), 0.0f);
  std::fill(w.pC.begin(), w.pC.end(), 0.0f);
  float* R hs = w.hs.data(); float* R dAs = w.dAs.data(); float* R pB = w.pB.data(); float* R pC = w.pC.data();
  for (int64_t e0 = 0; e0 < E; e0 += 16) {
    const __m512 d = _mm512_loadu_ps(D + e0);
    __m512 h[NS];
    for (int n = 0; n < NS; ++n) { h[n] = zero; _mm512_storeu_ps(hs + n * 16, zero); }
    for (int64_t k = 0; k < L; ++k) {  // recompute the states (and the gate's gradient, from the output)
      const int64_t row = row_at(b, k, L, reverse);
      float* R next = hs + (k + 1) * NS * 16;
      if (!mask[row]) {
        for (int n = 0; n < NS; ++n) _mm512_storeu_ps(next + n * 16, h[n]);
        if (z) _mm512_storeu_ps(gz + row * s.ldz + e0, zero);
        continue;
      }
      const __m512 dt = _mm512_loadu_ps(w.dts.data() + k * E + e0), ut = _mm512_loadu_ps(u + row * E + e0);
      const __m512 y = advance_lanes<NS>(h, dt, ut, d, B + row * s.ldB, C + row * s.ldC, At2 + e0, E,
                                         dAs + k * NS * 16, next);
      if (z) {  // d/dz of y * z sigmoid(z)
        const __m512 zt = _mm512_loadu_ps(z + row * s.ldz + e0), sg = _mm512_loadu_ps(w.sgz.data() + k * E + e0);
        const __m512 slope = _mm512_fmadd_ps(zt, _mm512_sub_ps(one, sg), one);
        _mm512_storeu_ps(gz + row * s.ldz + e0,
                         _mm512_mul_ps(_mm512_mul_ps(_mm512_loadu_ps(gy + row * E + e0), y), _mm512_mul_ps(sg, slope)));
      }
    }
    __m512 g[NS], gA[NS], gD = zero, gbias = zero;
    for (int n = 0; n < NS; ++n) { g[n] = zero; gA[n] = zero; }
    for (int64_t k = L - 1; k >= 0; --k) {
      const int64_t row = row_at(b, k, L, reverse);
      if (!mask[row]) {  // the state passed through; nothing here depends on the inputs
        _mm512_storeu_ps(gu + row * E + e0, zero);
        _mm512_storeu_ps(gdelta + row * E + e0, zero);
        continue;
      }
      const __m512 dt = _mm512_loadu_ps(w.dts.data() + k * E + e0), ut = _mm512_loadu_ps(u + row * E + e0);
      const __m512 du = _mm512_mul_ps(dt, ut);
      __m512 gyt = _mm512_loadu_ps(gy + row * E + e0);
      if (z)  // through the gate SiLU(z)
        gyt = _mm512_mul_ps(gyt, _mm512_mul_ps(_mm512_loadu_ps(z + row * s.ldz + e0),
                                               _mm512_loadu_ps(w.sgz.data() + k * E + e0)));
      const float* R Bt = B + row * s.ldB; const float* R Ct = C + row * s.ldC;
      const float* R hp = hs + k * NS * 16; const float* R ht = hp + NS * 16; const float* R dA = dAs + k * NS * 16;
      float* R pBk = pB + k * NS * 16; float* R pCk = pC + k * NS * 16;
      __m512 gdu = zero, gd = zero;
      for (int n = 0; n < NS; ++n) {
        g[n] = _mm512_fmadd_ps(gyt, _mm512_set1_ps(Ct[n]), g[n]);  // dL/dh_t
        _mm512_storeu_ps(pCk + n * 16, _mm512_fmadd_ps(gyt, _mm512_loadu_ps(ht + n * 16), _mm512_loadu_ps(pCk + n * 16)));
        gdu = _mm512_fmadd_ps(g[n], _mm512_set1_ps(Bt[n]), gdu);
        _mm512_storeu_ps(pBk + n * 16, _mm512_fmadd_ps(g[n], du, _mm512_loadu_ps(pBk + n * 16)));
        const __m512 dAn = _mm512_loadu_ps(dA + n * 16);
        const __m512 gdA = _mm512_mul_ps(_mm512_mul_ps(g[n], _mm512_loadu_ps(hp + n * 16)), dAn);  // through exp(dt A)
        gd = _mm512_fmadd_ps(gdA, _mm512_loadu_ps(At + n * E + e0), gd);
        gA[n] = _mm512_fmadd_ps(gdA, dt, gA[n]);
        g[n] = _mm512_mul_ps(g[n], dAn);  // on to h_{t-1}
      }
      __m512 gdt = _mm512_fmadd_ps(gdu, ut, gd);
      if (use_softplus) gdt = _mm512_mul_ps(gdt, _mm512_loadu_ps(w.sx.data() + k * E + e0));
      _mm512_storeu_ps(gdelta + row * E + e0, gdt);
      gbias = _mm512_add_ps(gbias, gdt);
      _mm512_storeu_ps(gu + row * E + e0, _mm512_fmadd_ps(gdu, dt, _mm512_mul_ps(gyt, d)));
      gD = _mm512_fmadd_ps(gyt, ut, gD);
    }
    for (int n = 0; n < NS; ++n)
      _mm512_storeu_ps(gAb + n * E + e0, _mm512_add_ps(_mm512_loadu_ps(gAb + n * E + e0), gA[n]));
    _mm512_storeu_ps(gDb + e0, _mm512_add_ps(_mm512_loadu_ps(gDb + e0), gD));
    _mm512_storeu_ps(gbb + e0, _mm512_add_ps(_mm512_loadu_ps(gbb + e0), gbias));
  }
  for (int64_t k = 0; k < L; ++k) {
    const int64_t row = row_at(b, k, L, reverse);
    for (int n = 0; n < NS; ++n) {
      gB[row * s.ldB + n] = mask[row] ? _mm512_reduce_add_ps(_mm512_loadu_ps(pB + (k * NS + n) * 16)) : 0.0f;
      gC[row * s.ldC + n] = mask[row] ? _mm512_reduce_add_ps(_mm512_loadu_ps(pC + (k * NS + n) * 16)) : 0.0f;
    }
  }
}
#endif

// u, delta, z, y [Bt, L, E]; At [N, E] (A transposed), At2 = At log2(e); B, C [Bt, L, N]; D, bias [E];
// mask [Bt, L].
template <typename T>
void scan_forward(const T* R u, const T* R delta, const T* R At, const T* R At2, const T* R B, const T* R C,
                  const T* R D, const T* R z, const T* R bias, const uint8_t* R mask, bool use_softplus, bool reverse,
                  T* R y, Shape s) {
  const int64_t L = s.L, E = s.E, N = s.N, ldz = s.ldz, ldB = s.ldB, ldC = s.ldC;
#ifdef __AVX512F__
  if constexpr (std::is_same_v<T, float>) {
    if (in_lanes(s)) {
      at::parallel_for(0, s.Bt, 1, [&](int64_t begin, int64_t end) {
        std::vector<float> dts(L * E), sg(E);
        with_states(N, [&](auto states) {
          for (int64_t b = begin; b < end; ++b)
            forward_sequence_lanes<decltype(states)::value>(u, delta, At2, B, C, D, z, bias, mask, use_softplus,
                                                            reverse, y, b, s, dts.data(), sg.data());
        });
      });
      return;
    }
  }
#endif
  at::parallel_for(0, s.Bt, 1, [&](int64_t begin, int64_t end) {
    std::vector<T> state(N * E), buffer(4 * E);
    T* R h = state.data(); T* R dt = buffer.data(); T* R du = dt + E; T* R dA = dt + 2 * E; T* R sg = dt + 3 * E;
    for (int64_t b = begin; b < end; ++b) {
      std::fill(state.begin(), state.end(), T(0));
      for (int64_t k = 0; k < L; ++k) {
        const int64_t row = row_at(b, k, L, reverse);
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
        if (z) gate(z + row * ldz, E, sg, yt);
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
#ifdef __AVX512F__
  if constexpr (std::is_same_v<T, float>) {
    if (in_lanes(s)) {
      for_each_chunk(s.chunks, s.Bt, [&](int64_t chunk, int64_t begin, int64_t end) {
        LaneScratch scratch(s);
        with_states(N, [&](auto states) {
          for (int64_t b = begin; b < end; ++b)
            backward_sequence_lanes<decltype(states)::value>(
                u, delta, At, At2, B, C, D, z, bias, mask, use_softplus, reverse, gy, gu, gdelta, gB, gC, gz,
                gAt + chunk * N * E, gD + chunk * E, gbias + chunk * E, b, s, scratch);
        });
      });
      return;
    }
  }
#endif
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
        const int64_t row = row_at(b, k, L, reverse);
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
        const int64_t row = row_at(b, k, L, reverse);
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
          softplus_slopes(delta + row * E, bias, E, x, sx);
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
