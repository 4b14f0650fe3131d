// Fused selective scan on the CPU (swift_pyg.kernels, used by swift_pyg.nn.mamba): for each sequence one pass over time, the
// state in a thread-local buffer laid out [N][E] so that the innermost loops run over the E channels.
#include <torch/extension.h>
#include <ATen/Parallel.h>
#include <cmath>
#include <vector>

#define R __restrict__

// u, delta, y [Bt, L, E]; At [N, E] (A transposed); B, C [Bt, L, N]; D [E].
template <typename T>
void scan_forward(const T* R u, const T* R delta, const T* R At, const T* R B, const T* R C, const T* R D,
                  T* R y, int64_t Bt, int64_t L, int64_t E, int64_t N) {
  at::parallel_for(0, Bt, 1, [&](int64_t begin, int64_t end) {
    std::vector<T> state(N * E), scaled(E);
    T* R h = state.data(); T* R du = scaled.data();
    for (int64_t b = begin; b < end; ++b) {
      std::fill(state.begin(), state.end(), T(0));
      for (int64_t t = 0; t < L; ++t) {
        const int64_t row = b * L + t;
        const T* R ut = u + row * E; const T* R dt = delta + row * E;
        T* R yt = y + row * E;
        for (int64_t e = 0; e < E; ++e) { du[e] = dt[e] * ut[e]; yt[e] = D[e] * ut[e]; }
        for (int64_t n = 0; n < N; ++n) {
          const T bn = B[row * N + n], cn = C[row * N + n];
          T* R hn = h + n * E; const T* R An = At + n * E;
          for (int64_t e = 0; e < E; ++e) {
            hn[e] = std::exp(dt[e] * An[e]) * hn[e] + du[e] * bn;
            yt[e] += hn[e] * cn;
          }
        }
      }
    }
  });
}

// Gradients of the scan; gAt [Bt, N, E] and gD [Bt, E] are per-sequence partial sums.
template <typename T>
void scan_backward(const T* R u, const T* R delta, const T* R At, const T* R B, const T* R C, const T* R D,
                   const T* R gy, T* R gu, T* R gdelta, T* R gAt, T* R gB, T* R gC, T* R gD,
                   int64_t Bt, int64_t L, int64_t E, int64_t N) {
  at::parallel_for(0, Bt, 1, [&](int64_t begin, int64_t end) {
    // states[0] = 0 is the state before the first step, states[t + 1] the state after step t.
    std::vector<T> states((L + 1) * N * E), grad(N * E), scaled(E), sums(2 * E);
    T* R hs = states.data(); T* R g = grad.data(); T* R du = scaled.data();
    T* R gdu = sums.data(); T* R gd = sums.data() + E;
    for (int64_t b = begin; b < end; ++b) {
      std::fill(states.begin(), states.begin() + N * E, T(0));
      for (int64_t t = 0; t < L; ++t) {  // recompute the states
        const int64_t row = b * L + t;
        const T* R ut = u + row * E; const T* R dt = delta + row * E;
        for (int64_t e = 0; e < E; ++e) du[e] = dt[e] * ut[e];
        for (int64_t n = 0; n < N; ++n) {
          const T bn = B[row * N + n];
          const T* R hp = hs + (t * N + n) * E; T* R ht = hs + ((t + 1) * N + n) * E; const T* R An = At + n * E;
          for (int64_t e = 0; e < E; ++e) ht[e] = std::exp(dt[e] * An[e]) * hp[e] + du[e] * bn;
        }
      }
      std::fill(grad.begin(), grad.end(), T(0));
      T* R gAb = gAt + b * N * E; T* R gDb = gD + b * E;
      for (int64_t t = L - 1; t >= 0; --t) {
        const int64_t row = b * L + t;
        const T* R ut = u + row * E; const T* R dt = delta + row * E; const T* R gyt = gy + row * E;
        for (int64_t e = 0; e < E; ++e) { du[e] = dt[e] * ut[e]; gdu[e] = 0; gd[e] = 0; }
        for (int64_t n = 0; n < N; ++n) {
          const T bn = B[row * N + n], cn = C[row * N + n];
          const T* R hp = hs + (t * N + n) * E; const T* R ht = hs + ((t + 1) * N + n) * E;
          const T* R An = At + n * E; T* R gn = g + n * E; T* R gAn = gAb + n * E;
          T gb = 0, gc = 0;
          for (int64_t e = 0; e < E; ++e) {
            gn[e] += gyt[e] * cn;                 // dL/dh_t
            gc += gyt[e] * ht[e];
            gdu[e] += gn[e] * bn;
            gb += gn[e] * du[e];
          }
          for (int64_t e = 0; e < E; ++e) {
            const T dA = std::exp(dt[e] * An[e]);
            const T gdA = gn[e] * hp[e] * dA;     // through exp(delta A)
            gd[e] += gdA * An[e];
            gAn[e] += gdA * dt[e];
            gn[e] *= dA;                          // on to h_{t-1}
          }
          gB[row * N + n] = gb; gC[row * N + n] = gc;
        }
        for (int64_t e = 0; e < E; ++e) {
          gdelta[row * E + e] = gd[e] + gdu[e] * ut[e];
          gu[row * E + e] = gdu[e] * dt[e] + gyt[e] * D[e];
          gDb[e] += gyt[e] * ut[e];
        }
      }
    }
  });
}

torch::Tensor selective_scan_forward(torch::Tensor u, torch::Tensor delta, torch::Tensor A, torch::Tensor B, torch::Tensor C,
                      torch::Tensor D) {
  auto y = torch::empty_like(u);
  auto At = A.t().contiguous();
  const int64_t Bt = u.size(0), L = u.size(1), E = u.size(2), N = A.size(1);
  AT_DISPATCH_FLOATING_TYPES(u.scalar_type(), "selective_scan_forward", [&] {
    scan_forward<scalar_t>(u.data_ptr<scalar_t>(), delta.data_ptr<scalar_t>(), At.data_ptr<scalar_t>(),
                           B.data_ptr<scalar_t>(), C.data_ptr<scalar_t>(), D.data_ptr<scalar_t>(),
                           y.data_ptr<scalar_t>(), Bt, L, E, N);
  });
  return y;
}

std::vector<torch::Tensor> selective_scan_backward(torch::Tensor u, torch::Tensor delta, torch::Tensor A, torch::Tensor B,
                                    torch::Tensor C, torch::Tensor D, torch::Tensor gy) {
  const int64_t Bt = u.size(0), L = u.size(1), E = u.size(2), N = A.size(1);
  auto At = A.t().contiguous();
  auto gu = torch::empty_like(u), gdelta = torch::empty_like(u);
  auto gAt = torch::zeros({Bt, N, E}, u.options()), gD = torch::zeros({Bt, E}, u.options());
  auto gB = torch::empty_like(B), gC = torch::empty_like(C);
  AT_DISPATCH_FLOATING_TYPES(u.scalar_type(), "selective_scan_backward", [&] {
    scan_backward<scalar_t>(u.data_ptr<scalar_t>(), delta.data_ptr<scalar_t>(), At.data_ptr<scalar_t>(),
                            B.data_ptr<scalar_t>(), C.data_ptr<scalar_t>(), D.data_ptr<scalar_t>(),
                            gy.data_ptr<scalar_t>(), gu.data_ptr<scalar_t>(), gdelta.data_ptr<scalar_t>(),
                            gAt.data_ptr<scalar_t>(), gB.data_ptr<scalar_t>(), gC.data_ptr<scalar_t>(),
                            gD.data_ptr<scalar_t>(), Bt, L, E, N);
  });
  return {gu, gdelta, gAt.sum(0).t(), gB, gC, gD.sum(0)};
}
