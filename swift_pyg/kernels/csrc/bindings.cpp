// The fused CPU kernels of swift_pyg (swift_pyg/kernels/__init__.py builds them on first use).
// pybind11 with ATen's tensor casters only: torch/extension.h (the whole C++ frontend) compiles several times slower.
#include <torch/csrc/utils/pybind.h>
#include <vector>

at::Tensor selective_scan_forward(at::Tensor u, at::Tensor delta, at::Tensor A, at::Tensor B,
                                  at::Tensor C, at::Tensor D, std::optional<at::Tensor> z,
                                  at::Tensor delta_bias, at::Tensor mask, bool delta_softplus, bool reverse);
std::vector<at::Tensor> selective_scan_backward(at::Tensor u, at::Tensor delta, at::Tensor A,
                                                at::Tensor B, at::Tensor C, at::Tensor D,
                                                std::optional<at::Tensor> z, at::Tensor delta_bias,
                                                at::Tensor mask, bool delta_softplus, bool reverse,
                                                at::Tensor gy, at::Tensor gB, at::Tensor gC,
                                                std::optional<at::Tensor> gz);
at::Tensor causal_conv_silu_forward(at::Tensor u, at::Tensor weight, at::Tensor bias, bool reverse);
std::vector<at::Tensor> causal_conv_silu_backward(at::Tensor u, at::Tensor weight, at::Tensor bias,
                                                  bool reverse, at::Tensor grad, at::Tensor gu);
at::Tensor pair_layer_forward(at::Tensor T, at::Tensor S, at::Tensor G, at::Tensor W, at::Tensor i,
                              at::Tensor j, at::Tensor scale);
std::vector<at::Tensor> pair_layer_backward(at::Tensor T, at::Tensor S, at::Tensor G, at::Tensor W,
                                            at::Tensor i, at::Tensor j, at::Tensor scale, at::Tensor grad,
                                            bool geometry_grad);
std::vector<at::Tensor> attention_forward(at::Tensor q, at::Tensor k, at::Tensor v, at::Tensor keep,
                                          at::Tensor rows, int64_t heads, double scale);
std::vector<at::Tensor> attention_backward(at::Tensor q, at::Tensor k, at::Tensor v, at::Tensor keep,
                                           at::Tensor rows, at::Tensor prob, at::Tensor grad, int64_t heads,
                                           double scale);
void anneal_cpu(at::Tensor cols, at::Tensor connection, at::Tensor order, at::Tensor n_members,
                at::Tensor n_candidates, at::Tensor conn, at::Tensor iso, at::Tensor cost, at::Tensor a,
                at::Tensor bt, at::Tensor self_index, at::Tensor scene_base, at::Tensor temperatures,
                at::Tensor u_member, at::Tensor u_candidate, at::Tensor u_accept, at::Tensor pick_remove,
                at::Tensor pick_add, double big);

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  m.def("selective_scan_forward", &selective_scan_forward, "selective scan, forward (CPU)");
  m.def("selective_scan_backward", &selective_scan_backward, "selective scan, backward (CPU)");
  m.def("causal_conv_silu_forward", &causal_conv_silu_forward, "causal depthwise conv + SiLU, forward (CPU)");
  m.def("causal_conv_silu_backward", &causal_conv_silu_backward, "causal depthwise conv + SiLU, backward (CPU)");
  m.def("pair_layer_forward", &pair_layer_forward, "graph learner's pair first layer + ReLU, forward (CPU)");
  m.def("pair_layer_backward", &pair_layer_backward, "graph learner's pair first layer + ReLU, backward (CPU)");
  m.def("attention_forward", &attention_forward, "multi-head attention over short key sequences, forward (CPU)");
  m.def("attention_backward", &attention_backward, "multi-head attention over short key sequences, backward (CPU)");
  m.def("anneal", &anneal_cpu, "Algorithm 1, one fused chain per agent (CPU)");
}
