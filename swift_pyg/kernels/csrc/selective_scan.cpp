// Fused selective scan on the CPU (swift_pyg.kernels, used by swift_pyg.nn.mamba), with mamba_ssm's
// selective_scan_fn options fused in: delta = softplus(delta + delta_bias) (softplus optional), the gate
// y * SiLU(z) (optional), a step mask (masked steps leave the state unchanged and output zero), and the
// direction (reverse: the recurrence runs from the last step to the first, as a flipped sequence would).
// For each sequence one pass over time, the state in a thread-local buffer laid out [N][E] so that the
// innermost loops run over the E channels.
#include <ATen/ATen.h>  // not torch/extension.h: ATen alone compiles in a fraction of the time
#include <ATen/Parallel.h>
#include <cmath>
#include <vector>

#define R __restrict__
// Vectorize without runtime alias checks: the loops run over E = 64 channels, about as many instructions
// as the checks and peeled remainders of an unannotated loop.
#define SIMD _Pragma("omp simd")

namespace {

template <typename T> inline T softplus(T x) { return x > T(20) ? x : std::log1p(std::exp(x)); }
template <typename T> inline T sigmoid(T x) { return T(1) / (T(1) + std::exp(-x)); }

// The step sizes of one row: softplus(delta + bias) or delta + bias, written to out [E].
template <typename T>
inline void step_sizes(const T* R raw, const T* R bias, bool use_softplus, int64_t E, T* R out) {
  if (use_softplus) {
    SIMD for (int64_t e = 0; e < E; ++e) out[e] = softplus(raw[e] + bias[e]);
  } else {
    SIMD for (int64_t e = 0; e < E; ++e) out[e] = raw[e] + bias[e];
  }
}

struct Shape { int64_t Bt, L, E, N; };

// u, delta, z, y [Bt, L, E]; At [N, E] (A transposed); B, C [Bt, L, N]; D, bias [E]; mask [Bt, L].
template <typename T>
void scan_forward(const T* R u, const T* R delta, const T* R At, const T* R B, const T* R C, const T* R D,
                  const T* R z, const T* R bias, const uint8_t* R mask, bool use_softplus, bool reverse, T* R y,
                  Shape s) {
  const int64_t L = s.L, E = s.E, N = s.N;
  at::parallel_for(0, s.Bt, 1, [&](int64_t begin, int64_t end) {
    std::vector<T> state(N * E), buffer(2 * E);
    T* R h = state.data(); T* R dt = buffer.data(); T* R du = buffer.data() + E;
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
          const T bn = B[row * N + n], cn = C[row * N + n];
          T* R hn = h + n * E; const T* R An = At + n * E;
          SIMD for (int64_t e = 0; e < E; ++e) {
            hn[e] = std::exp(dt[e] * An[e]) * hn[e] + du[e] * bn;
            yt[e] += hn[e] * cn;
          }
        }
        if (z) {
          const T* R zt = z + row * E;
          SIMD for (int64_t e = 0; e < E; ++e) yt[e] *= zt[e] * sigmoid(zt[e]);
        }
      }
    }
  });
}

// Gradients; gAt [Bt, N, E], gD and gbias [Bt, E] are per-sequence partial sums. The states and exp(delta A)
// are recomputed once per sequence and kept in thread-local buffers.
template <typename T>
void scan_backward(const T* R u, const T* R delta, const T* R At, const T* R B, const T* R C, const T* R D,
                   const T* R z, const T* R bias, const uint8_t* R mask, bool use_softplus, bool reverse, const T* R gy,
                   T* R gu, T* R gdelta, T* R gAt, T* R gB, T* R gC, T* R gD, T* R gz, T* R gbias, Shape s) {
  const int64_t L = s.L, E = s.E, N = s.N;
  at::parallel_for(0, s.Bt, 1, [&](int64_t begin, int64_t end) {
    // By step k of the recurrence (time t = k, or L - 1 - k in reverse): states[k + 1] is the state after
    // step k (states[0] = 0), dts[k] its step sizes, dAs[k] its exp(delta A).
    std::vector<T> states((L + 1) * N * E), decays(L * N * E), dts(L * E), grad(N * E), buffer(6 * E);
    T* R hs = states.data(); T* R dAs = decays.data(); T* R g = grad.data();
    T* R du = buffer.data(); T* R gdu = du + E; T* R gd = du + 2 * E; T* R gyt = du + 3 * E; T* R yt = du + 4 * E;
    T* R sg = du + 5 * E;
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
          if (z) { __builtin_prefetch(z + row * E + e); __builtin_prefetch(gz + row * E + e, 1); }
        }
        step_sizes(delta + row * E, bias, use_softplus, E, dt);
        SIMD for (int64_t e = 0; e < E; ++e) du[e] = dt[e] * ut[e];
        for (int64_t n = 0; n < N; ++n) {
          const T bn = B[row * N + n];
          const T* R hp = prev + n * E; T* R ht = next + n * E; const T* R An = At + n * E;
          T* R dA = dAs + (k * N + n) * E;
          SIMD for (int64_t e = 0; e < E; ++e) { dA[e] = std::exp(dt[e] * An[e]); ht[e] = dA[e] * hp[e] + du[e] * bn; }
        }
      }
      std::fill(grad.begin(), grad.end(), T(0));
      T* R gAb = gAt + b * N * E; T* R gDb = gD + b * E; T* R gbb = gbias + b * E;
      for (int64_t k = L - 1; k >= 0; --k) {
        const int64_t row = b * L + (reverse ? L - 1 - k : k);
        if (!mask[row]) {  // the state passed through; nothing here depends on the inputs
          std::fill(gu + row * E, gu + (row + 1) * E, T(0));
          std::fill(gdelta + row * E, gdelta + (row + 1) * E, T(0));
          if (z) std::fill(gz + row * E, gz + (row + 1) * E, T(0));
          std::fill(gB + row * N, gB + (row + 1) * N, T(0));
          std::fill(gC + row * N, gC + (row + 1) * N, T(0));
          continue;
        }
        // Every per-step loop is branch-free so that it vectorizes (a conditional inside one kept exp scalar).
        const T* R ut = u + row * E; const T* R dt = dts.data() + k * E; const T* R gyr = gy + row * E;
        SIMD for (int64_t e = 0; e < E; ++e) { du[e] = dt[e] * ut[e]; gdu[e] = 0; gd[e] = 0; yt[e] = D[e] * ut[e]; }
        if (z) {  // through the gate SiLU(z)
          const T* R zt = z + row * E;
          SIMD for (int64_t e = 0; e < E; ++e) { sg[e] = sigmoid(zt[e]); gyt[e] = gyr[e] * zt[e] * sg[e]; }
        } else {
          std::copy(gyr, gyr + E, gyt);
        }
        for (int64_t n = 0; n < N; ++n) {
          const T bn = B[row * N + n], cn = C[row * N + n];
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
          gB[row * N + n] = gb; gC[row * N + n] = gc;
        }
        T* R gdt = gdelta + row * E;
        SIMD for (int64_t e = 0; e < E; ++e) gdt[e] = gd[e] + gdu[e] * ut[e];
        if (use_softplus) {
          const T* R raw = delta + row * E;
          SIMD for (int64_t e = 0; e < E; ++e) gdt[e] *= sigmoid(raw[e] + bias[e]);
        }
        T* R gut = gu + row * E;
        SIMD for (int64_t e = 0; e < E; ++e) {
          gbb[e] += gdt[e];
          gut[e] = gdu[e] * dt[e] + gyt[e] * D[e];
          gDb[e] += gyt[e] * ut[e];
        }
        if (z) {  // d/dz of y * z sigmoid(z)
          const T* R zt = z + row * E; T* R gzt = gz + row * E;
          SIMD for (int64_t e = 0; e < E; ++e) gzt[e] = gyr[e] * yt[e] * sg[e] * (T(1) + zt[e] * (T(1) - sg[e]));
        }
      }
    }
  });
}

}  // namespace

at::Tensor selective_scan_forward(at::Tensor u, at::Tensor delta, at::Tensor A, at::Tensor B,
                                     at::Tensor C, at::Tensor D, std::optional<at::Tensor> z,
                                     at::Tensor delta_bias, at::Tensor mask, bool delta_softplus, bool reverse) {
  auto y = at::empty_like(u);
  auto At = A.t().contiguous();
  const Shape s{u.size(0), u.size(1), u.size(2), A.size(1)};
  AT_DISPATCH_FLOATING_TYPES(u.scalar_type(), "selective_scan_forward", [&] {
    scan_forward<scalar_t>(u.data_ptr<scalar_t>(), delta.data_ptr<scalar_t>(), At.data_ptr<scalar_t>(),
                           B.data_ptr<scalar_t>(), C.data_ptr<scalar_t>(), D.data_ptr<scalar_t>(),
                           z ? z->data_ptr<scalar_t>() : nullptr, delta_bias.data_ptr<scalar_t>(),
                           mask.data_ptr<uint8_t>(), delta_softplus, reverse, y.data_ptr<scalar_t>(), s);
  });
  return y;
}

// {gu, gdelta, gA, gB, gC, gD, gz (undefined without z), gdelta_bias}
std::vector<at::Tensor> selective_scan_backward(at::Tensor u, at::Tensor delta, at::Tensor A,
                                                   at::Tensor B, at::Tensor C, at::Tensor D,
                                                   std::optional<at::Tensor> z, at::Tensor delta_bias,
                                                   at::Tensor mask, bool delta_softplus, bool reverse,
                                                   at::Tensor gy) {
  const Shape s{u.size(0), u.size(1), u.size(2), A.size(1)};
  auto At = A.t().contiguous();
  auto gu = at::empty_like(u), gdelta = at::empty_like(u);
  auto gz = z ? at::empty_like(u) : at::Tensor();
  auto gAt = at::zeros({s.Bt, s.N, s.E}, u.options());
  auto gD = at::zeros({s.Bt, s.E}, u.options()), gbias = at::zeros({s.Bt, s.E}, u.options());
  auto gB = at::empty_like(B), gC = at::empty_like(C);
  AT_DISPATCH_FLOATING_TYPES(u.scalar_type(), "selective_scan_backward", [&] {
    scan_backward<scalar_t>(u.data_ptr<scalar_t>(), delta.data_ptr<scalar_t>(), At.data_ptr<scalar_t>(),
                            B.data_ptr<scalar_t>(), C.data_ptr<scalar_t>(), D.data_ptr<scalar_t>(),
                            z ? z->data_ptr<scalar_t>() : nullptr, delta_bias.data_ptr<scalar_t>(),
                            mask.data_ptr<uint8_t>(), delta_softplus, reverse, gy.data_ptr<scalar_t>(),
                            gu.data_ptr<scalar_t>(), gdelta.data_ptr<scalar_t>(), gAt.data_ptr<scalar_t>(),
                            gB.data_ptr<scalar_t>(), gC.data_ptr<scalar_t>(), gD.data_ptr<scalar_t>(),
                            z ? gz.data_ptr<scalar_t>() : nullptr, gbias.data_ptr<scalar_t>(), s);
  });
  return {gu, gdelta, gAt.sum(0).t(), gB, gC, gD.sum(0), gz, gbias.sum(0)};
}
