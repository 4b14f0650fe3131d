// The first layer of the graph learner's pair MLPs, fused (swift_pyg.nn.graph_learner):
// out[p, c] = relu(T[i[p], c] + S[j[p], c] + sum_f W[c, f] G[p, f]) * scale[p, c / (C / K)],
// with T, S [N, C] per-agent terms gathered by each pair's target i and source j, G [P, F] the pair's own
// features, W [C, F] and scale [P, K] (one factor per group of C / K channels). PyTorch writes every gather,
// sum and the ReLU as its own [P, C] tensor (P ~ N^2 pairs); here each pair row is computed once in
// registers, and the backward pass recomputes it and scatters into per-thread [N, C] buffers that stay in
// cache, instead of storing the pre-activations.
#include <ATen/ATen.h>  // not torch/extension.h: ATen alone compiles in a fraction of the time
#include <ATen/Parallel.h>
#include <algorithm>
#include <vector>

#include "common.h"

#define R __restrict__
#define SIMD _Pragma("omp simd")

namespace {

struct Sizes { int64_t P, C, F, K; };

// pre[c] = T[i, c] + S[j, c] + sum_f Wt[f, c] g[f] for one pair (Wt = W transposed, [F, C]).
template <typename T>
inline void pre_activation(const T* R ti, const T* R sj, const T* R g, const T* R Wt, Sizes s, T* R pre) {
  SIMD for (int64_t c = 0; c < s.C; ++c) pre[c] = ti[c] + sj[c];
  for (int64_t f = 0; f < s.F; ++f) {
    const T gf = g[f]; const T* R w = Wt + f * s.C;
    SIMD for (int64_t c = 0; c < s.C; ++c) pre[c] += w[c] * gf;
  }
}

}  // namespace

// T, S [N, C]; G [P, F]; W [C, F]; i, j [P] int64; scale [P, K] -> out [P, C]
at::Tensor pair_layer_forward(at::Tensor T_, at::Tensor S_, at::Tensor G_, at::Tensor W_, at::Tensor i_,
                              at::Tensor j_, at::Tensor scale_) {
  const Sizes s{G_.size(0), T_.size(1), G_.size(1), scale_.size(1)};
  auto out = at::empty({s.P, s.C}, T_.options());
  auto Wt_ = W_.t().contiguous();
  AT_DISPATCH_FLOATING_TYPES(T_.scalar_type(), "pair_layer_forward", [&] {
    const scalar_t* T = T_.data_ptr<scalar_t>(); const scalar_t* S = S_.data_ptr<scalar_t>();
    const scalar_t* G = G_.data_ptr<scalar_t>(); const scalar_t* Wt = Wt_.data_ptr<scalar_t>();
    const scalar_t* scale = scale_.data_ptr<scalar_t>(); scalar_t* o = out.data_ptr<scalar_t>();
    const int64_t* i = i_.data_ptr<int64_t>(); const int64_t* j = j_.data_ptr<int64_t>();
    const int64_t group = s.C / s.K;
    at::parallel_for(0, s.P, 256, [&](int64_t begin, int64_t end) {
      for (int64_t p = begin; p < end; ++p) {
        scalar_t* R op = o + p * s.C;
        pre_activation(T + i[p] * s.C, S + j[p] * s.C, G + p * s.F, Wt, s, op);
        for (int64_t k = 0; k < s.K; ++k) {
          const scalar_t a = scale[p * s.K + k]; scalar_t* R ok = op + k * group;
          SIMD for (int64_t c = 0; c < group; ++c) ok[c] = std::max(ok[c], scalar_t(0)) * a;
        }
      }
    });
  });
  return out;
}

// {grad T [N, C], grad S [N, C], grad G [P, F] (empty without geometry_grad), grad W [C, F], grad scale [P, K]}
std::vector<at::Tensor> pair_layer_backward(at::Tensor T_, at::Tensor S_, at::Tensor G_, at::Tensor W_,
                                            at::Tensor i_, at::Tensor j_, at::Tensor scale_, at::Tensor grad_,
                                            bool geometry_grad) {
  const Sizes s{G_.size(0), T_.size(1), G_.size(1), scale_.size(1)};
  const int64_t N = T_.size(0), chunks = chunk_count(s.P);
  auto Wt_ = W_.t().contiguous();
  auto gT_ = at::zeros({chunks, N, s.C}, T_.options()), gS_ = at::zeros({chunks, N, s.C}, T_.options());
  auto gWt_ = at::zeros({chunks, s.F, s.C}, T_.options());
  auto gG_ = at::empty({geometry_grad ? s.P : 0, s.F}, T_.options()), gscale_ = at::empty({s.P, s.K}, T_.options());
  AT_DISPATCH_FLOATING_TYPES(T_.scalar_type(), "pair_layer_backward", [&] {
    const scalar_t* T = T_.data_ptr<scalar_t>(); const scalar_t* S = S_.data_ptr<scalar_t>();
    const scalar_t* G = G_.data_ptr<scalar_t>(); const scalar_t* Wt = Wt_.data_ptr<scalar_t>();
    const scalar_t* scale = scale_.data_ptr<scalar_t>(); const scalar_t* gout = grad_.data_ptr<scalar_t>();
    const int64_t* i = i_.data_ptr<int64_t>(); const int64_t* j = j_.data_ptr<int64_t>();
    scalar_t* gG = gG_.data_ptr<scalar_t>(); scalar_t* gscale = gscale_.data_ptr<scalar_t>();
    const int64_t group = s.C / s.K;
    for_each_chunk(chunks, s.P, [&](int64_t chunk, int64_t begin, int64_t end) {
      std::vector<scalar_t> buffer(2 * s.C);
      scalar_t* R pre = buffer.data(); scalar_t* R gpre = buffer.data() + s.C;
      scalar_t* gT = gT_.data_ptr<scalar_t>() + chunk * N * s.C;
      scalar_t* gS = gS_.data_ptr<scalar_t>() + chunk * N * s.C;
      scalar_t* R gWt = gWt_.data_ptr<scalar_t>() + chunk * s.F * s.C;
      for (int64_t p = begin; p < end; ++p) {
        const scalar_t* R gp = gout + p * s.C;
        pre_activation(T + i[p] * s.C, S + j[p] * s.C, G + p * s.F, Wt, s, pre);
        // out = relu(pre) a: d/da = sum grad relu(pre), d/dpre = grad a [pre > 0]
        for (int64_t k = 0; k < s.K; ++k) {
          const scalar_t a = scale[p * s.K + k];
          const scalar_t* R pk = pre + k * group; const scalar_t* R gk = gp + k * group;
          scalar_t* R gpk = gpre + k * group;
          scalar_t ga = 0;
          _Pragma("omp simd reduction(+:ga)") for (int64_t c = 0; c < group; ++c) {
            const bool on = pk[c] > scalar_t(0);
            ga += on ? gk[c] * pk[c] : scalar_t(0);
            gpk[c] = on ? gk[c] * a : scalar_t(0);
          }
          gscale[p * s.K + k] = ga;
        }
        scalar_t* R gti = gT + i[p] * s.C; scalar_t* R gsj = gS + j[p] * s.C;
        SIMD for (int64_t c = 0; c < s.C; ++c) { gti[c] += gpre[c]; gsj[c] += gpre[c]; }
        for (int64_t f = 0; f < s.F; ++f) {
          const scalar_t gf = G[p * s.F + f]; scalar_t* R gw = gWt + f * s.C;
          SIMD for (int64_t c = 0; c < s.C; ++c) gw[c] += gpre[c] * gf;
        }
        if (geometry_grad) {
          for (int64_t f = 0; f < s.F; ++f) {
            const scalar_t* R w = Wt + f * s.C;
            scalar_t acc = 0;
            _Pragma("omp simd reduction(+:acc)") for (int64_t c = 0; c < s.C; ++c) acc += gpre[c] * w[c];
            gG[p * s.F + f] = acc;
          }
        }
      }
    });
  });
  return {gT_.sum(0), gS_.sum(0), gG_, gWt_.sum(0).t().contiguous(), gscale_};
}
