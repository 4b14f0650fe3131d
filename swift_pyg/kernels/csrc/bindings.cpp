// The fused CPU kernels of swift_pyg (swift_pyg/kernels/__init__.py builds them on first use).
#include <torch/extension.h>
#include <vector>

torch::Tensor selective_scan_forward(torch::Tensor u, torch::Tensor delta, torch::Tensor A, torch::Tensor B,
                                     torch::Tensor C, torch::Tensor D, std::optional<torch::Tensor> z,
                                     torch::Tensor delta_bias, torch::Tensor mask, bool delta_softplus, bool reverse);
std::vector<torch::Tensor> selective_scan_backward(torch::Tensor u, torch::Tensor delta, torch::Tensor A,
                                                   torch::Tensor B, torch::Tensor C, torch::Tensor D,
                                                   std::optional<torch::Tensor> z, torch::Tensor delta_bias,
                                                   torch::Tensor mask, bool delta_softplus, bool reverse,
                                                   torch::Tensor gy, torch::Tensor gB, torch::Tensor gC,
                                                   std::optional<torch::Tensor> gz);
torch::Tensor causal_conv_silu_forward(torch::Tensor u, torch::Tensor weight, torch::Tensor bias, bool reverse);
std::vector<torch::Tensor> causal_conv_silu_backward(torch::Tensor u, torch::Tensor weight, torch::Tensor bias,
                                                     bool reverse, torch::Tensor grad, torch::Tensor gu);
torch::Tensor pair_layer_forward(torch::Tensor T, torch::Tensor S, torch::Tensor G, torch::Tensor W, torch::Tensor i,
                                 torch::Tensor j, torch::Tensor scale);
std::vector<torch::Tensor> pair_layer_backward(torch::Tensor T, torch::Tensor S, torch::Tensor G, torch::Tensor W,
                                               torch::Tensor i, torch::Tensor j, torch::Tensor scale, torch::Tensor grad,
                                               bool geometry_grad);
std::vector<torch::Tensor> attention_forward(torch::Tensor q, torch::Tensor k, torch::Tensor v, torch::Tensor keep,
                                             int64_t heads, double scale);
std::vector<torch::Tensor> attention_backward(torch::Tensor q, torch::Tensor k, torch::Tensor v, torch::Tensor prob,
                                              torch::Tensor grad, int64_t heads, double scale);
void anneal_cpu(torch::Tensor cols, torch::Tensor connection, torch::Tensor order, torch::Tensor n_members,
                torch::Tensor n_candidates, torch::Tensor conn, torch::Tensor iso, torch::Tensor cost, torch::Tensor a,
                torch::Tensor bt, torch::Tensor self_index, torch::Tensor scene_base, torch::Tensor temperatures,
                torch::Tensor u_member, torch::Tensor u_candidate, torch::Tensor u_accept, torch::Tensor pick_remove,
                torch::Tensor pick_add, double big);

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
