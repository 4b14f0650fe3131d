import pytest
import torch

from swift_pyg.dense import dense_batch
from swift_pyg.nn import DynamicEncoder, HybridDecoder, StaticEncoder


def inputs(n=5, h=16, k=6, d=8):
    torch.manual_seed(0)
    batch = torch.tensor([0, 0, 0, 1, 1])[:n]
    keys, key_mask = dense_batch(torch.randn(n, d), batch)
    mask = torch.ones(n, h, dtype=torch.bool)
    mask[0, :4] = False
    return torch.randn(n, h, d), mask, torch.randn(n, k, d), keys, key_mask, batch


def test_each_stage_works_on_its_own():
    q_s, mask, q_d, keys, key_mask, batch = inputs()
    static = StaticEncoder(8, heads=2)(q_s, mask, keys, key_mask, batch)
    dynamic = DynamicEncoder(8, heads=2)(q_d, keys, key_mask, batch)
    modes = HybridDecoder(8, modes=6, heads=2)(dynamic, static, mask)
    assert static.shape == q_s.shape and dynamic.shape == q_d.shape and modes.shape == q_d.shape
    with pytest.raises(ValueError, match="fusion"):
        HybridDecoder(8, modes=6, fusion="sum")


@pytest.mark.parametrize("fusion", ["attention", "concat", "add"])
def test_the_hybrid_query_treats_the_modes_as_a_set(fusion):
    """Eqs. hybrid1/hybrid2 have no positional encoding: permuting the K dynamic queries permutes Q_h. (The Mamba
    of eq. hybrid3 then reads the modes as a sequence, as the paper's phi_BM does.)"""
    q_s, mask, q_d, *_ = inputs()
    order = torch.tensor([3, 0, 5, 1, 4, 2])
    torch.manual_seed(1)
    decoder = HybridDecoder(8, modes=6, fusion=fusion, heads=2).eval()
    with torch.no_grad():
        permuted = decoder.self_attention(decoder.fuse(q_d[:, order], q_s, mask))
        query = decoder.self_attention(decoder.fuse(q_d, q_s, mask))
    torch.testing.assert_close(query[:, order], permuted, atol=1e-5, rtol=0)
