// Causal depthwise convolution over time followed by SiLU, fused (swift_pyg.nn.mamba's short convolution):
// out[b, t, e] = silu(bias[e] + sum_k w[e, k] u[b, t - (W - 1) + k, e]), steps before the start being zero;
// reverse: u[b, t + (W - 1) - k, e] (anti-causal: the causal convolution of the flipped sequence, flipped back).
// u (and its gradient) may be a row-strided view, as the input half of in_proj's output is in
// swift_pyg.nn.fused.FusedMambaInner; the output is contiguous.
#include <ATen/ATen.h>  // not torch/extension.h: ATen alone compiles in a fraction of the time
#include <ATen/Parallel.h>
#include <cmath>
#include <vector>

#include "common.h"

#define R __restrict__

namespace {

// The input step tap k reads at output step t (-1: outside the sequence).
inline int64_t source(int64_t t, int64_t k, int64_t L, int64_t W, bool reverse) {
  const int64_t s = reverse ? t + (W - 1) - k : t - (W - 1) + k;
  return s < 0 || s >= L ? -1 : s;
}

// pre[t] = bias + sum_k w[k] u[source(t, k)] for one sequence (rows ld apart), into pre [L, E]; w is [W, E]
// (transposed).
template <typename T>
inline void convolve(const T* R u, int64_t ld, const T* R wt, const T* R bias, int64_t L, int64_t E, int64_t W,
                     bool reverse, T* R pre) {
  for (int64_t t = 0; t < L; ++t) {
    T* R p = pre + t * E;
    for (int64_t e = 0; e < E; ++e) p[e] = bias[e];
    for (int64_t k = 0; k < W; ++k) {
      const int64_t s = source(t, k, L, W, reverse);
      if (s < 0) continue;
      const T* R us = u + s * ld; const T* R wk = wt + k * E;
      for (int64_t e = 0; e < E; ++e) p[e] += wk[e] * us[e];
    }
  }
}

}  // namespace

// u [Bt, L, E], weight [E, W], bias [E] -> silu(conv) [Bt, L, E]
at::Tensor causal_conv_silu_forward(at::Tensor u, at::Tensor weight, at::Tensor bias, bool reverse) {
  const int64_t Bt = u.size(0), L = u.size(1), E = u.size(2), W = weight.size(1), ld = row_stride(u, "causal conv: u");
  auto out = at::empty({Bt, L, E}, u.options());
  auto wt = weight.t().contiguous();
  AT_DISPATCH_FLOATING_TYPES(u.scalar_type(), "causal_conv_silu_forward", [&] {
    const scalar_t* up = u.data_ptr<scalar_t>(); const scalar_t* w = wt.data_ptr<scalar_t>();
    const scalar_t* bp = bias.data_ptr<scalar_t>(); scalar_t* op = out.data_ptr<scalar_t>();
    at::parallel_for(0, Bt, 1, [&](int64_t begin, int64_t end) {
      std::vector<scalar_t> buffer(L * E);
      scalar_t* R sg = buffer.data();
      for (int64_t b = begin; b < end; ++b) {
        scalar_t* R o = op + b * L * E;
        convolve(up + b * L * ld, ld, w, bp, L, E, W, reverse, o);
        sigmoids(o, L * E, sg);
        for (int64_t i = 0; i < L * E; ++i) o[i] *= sg[i];
      }
    });
  });
  return out;
}

// Writes grad u into gu (laid out as u); returns {grad weight [E, W], grad bias [E]}.
std::vector<at::Tensor> causal_conv_silu_backward(at::Tensor u, at::Tensor weight, at::Tensor bias,
                                                     bool reverse, at::Tensor grad, at::Tensor gu) {
  const int64_t Bt = u.size(0), L = u.size(1), E = u.size(2), W = weight.size(1), ld = row_stride(u, "causal conv: u");
  TORCH_CHECK(gu.strides() == u.strides() && grad.is_contiguous(),
              "causal conv backward: gu must be laid out as u, and the output gradient contiguous");
  auto wt = weight.t().contiguous();
  const int64_t chunks = chunk_count(Bt);  // per-chunk partial sums of the weight and bias gradients
  auto gw = at::zeros({chunks, W, E}, u.options()), gb = at::zeros({chunks, E}, u.options());
  AT_DISPATCH_FLOATING_TYPES(u.scalar_type(), "causal_conv_silu_backward", [&] {
    const scalar_t* up = u.data_ptr<scalar_t>(); const scalar_t* w = wt.data_ptr<scalar_t>();
    const scalar_t* bp = bias.data_ptr<scalar_t>(); const scalar_t* gp = grad.data_ptr<scalar_t>();
    scalar_t* gup = gu.data_ptr<scalar_t>(); scalar_t* gwp = gw.data_ptr<scalar_t>(); scalar_t* gbp = gb.data_ptr<scalar_t>();
    for_each_chunk(chunks, Bt, [&](int64_t chunk, int64_t begin, int64_t end) {
      std::vector<scalar_t> buffer(2 * L * E);
      scalar_t* R g = buffer.data(); scalar_t* R sg = g + L * E;
      scalar_t* R gwb = gwp + chunk * W * E; scalar_t* R gbb = gbp + chunk * E;
      for (int64_t b = begin; b < end; ++b) {
        const scalar_t* R ub = up + b * L * ld; const scalar_t* R gy = gp + b * L * E;
        scalar_t* R gub = gup + b * L * ld;
        convolve(ub, ld, w, bp, L, E, W, reverse, g);
        sigmoids(g, L * E, sg);
        for (int64_t i = 0; i < L * E; ++i)  // through SiLU: g = dL/dpre
          g[i] = gy[i] * sg[i] * (scalar_t(1) + g[i] * (scalar_t(1) - sg[i]));
        for (int64_t t = 0; t < L; ++t) std::fill(gub + t * ld, gub + t * ld + E, scalar_t(0));
        for (int64_t t = 0; t < L; ++t) {
          const scalar_t* R gt = g + t * E;
          for (int64_t e = 0; e < E; ++e) gbb[e] += gt[e];
          for (int64_t k = 0; k < W; ++k) {
            const int64_t s = source(t, k, L, W, reverse);
            if (s < 0) continue;
            const scalar_t* R us = ub + s * ld; const scalar_t* R wk = w + k * E;
            scalar_t* R gus = gub + s * ld; scalar_t* R gwk = gwb + k * E;
            for (int64_t e = 0; e < E; ++e) { gus[e] += gt[e] * wk[e]; gwk[e] += gt[e] * us[e]; }
          }
        }
      }
    });
  });
  return {gw.sum(0).t().contiguous(), gb.sum(0)};
}
