import math

import torch

from swift_pyg.nn import AttentionBlock, BiMamba, Mamba, positional_encoding, selective_scan


def naive_scan(u, delta, A, B, C, D):
    """h_t = exp(delta_t A) h_{t-1} + delta_t B_t u_t, y_t = C_t h_t + D u_t, one scalar at a time."""
    bt, length, e = u.shape
    n = A.size(1)
    y = torch.zeros_like(u)
    for b in range(bt):
        for c in range(e):
            h = [0.0] * n
            for t in range(length):
                for s in range(n):
                    h[s] = math.exp(delta[b, t, c] * A[c, s]) * h[s] + delta[b, t, c] * B[b, t, s] * u[b, t, c]
                y[b, t, c] = sum(C[b, t, s] * h[s] for s in range(n)) + D[c] * u[b, t, c]
    return y


def test_selective_scan_equals_the_sequential_recurrence():
    g = torch.Generator().manual_seed(0)
    u, delta = torch.randn(2, 7, 3, generator=g, dtype=torch.float64), torch.rand(2, 7, 3, generator=g, dtype=torch.float64)
    A = -torch.rand(3, 4, generator=g, dtype=torch.float64) * 2
    B, C = torch.randn(2, 7, 4, generator=g, dtype=torch.float64), torch.randn(2, 7, 4, generator=g, dtype=torch.float64)
    D = torch.randn(3, generator=g, dtype=torch.float64)
    assert torch.allclose(selective_scan(u, delta, A, B, C, D), naive_scan(u, delta, A, B, C, D), atol=1e-12)


def test_mamba_is_causal_and_respects_masks():
    torch.manual_seed(0)
    block = Mamba(8, d_state=4).double()
    x = torch.randn(3, 10, 8, dtype=torch.float64)
    later = x.clone()
    later[:, 6:] += torch.randn_like(later[:, 6:])
    assert torch.allclose(block(x)[:, :6], block(later)[:, :6], atol=1e-12)  # the future does not leak back
    mask = torch.ones(3, 10, dtype=torch.bool)
    mask[0, :3] = False
    mask[1, 4:6] = False
    changed = x.clone()
    changed[~mask] = 1e3
    assert torch.allclose(block(x, mask), block(changed, mask), atol=1e-10)
    assert (block(x, mask)[~mask] == 0).all()


def test_bimamba_sees_both_directions_and_respects_masks():
    torch.manual_seed(1)
    block = BiMamba(8, d_state=4).double()
    x = torch.randn(2, 9, 8, dtype=torch.float64)
    for t in (0, 8):  # a change at either end reaches the middle
        other = x.clone()
        other[:, t] += 1.0
        assert not torch.allclose(block(x)[:, 4], block(other)[:, 4])
    mask = torch.rand(2, 9, generator=torch.Generator().manual_seed(2)) > 0.3
    changed = x.clone()
    changed[~mask] = -50.0
    assert torch.allclose(block(x, mask), block(changed, mask), atol=1e-10)
    block(x, mask).sum().backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in block.parameters())


def test_positional_encoding_and_attention_masks():
    pe = positional_encoding(5, 6)
    assert pe.shape == (5, 6) and torch.allclose(pe[0], torch.tensor([0.0, 1.0] * 3))
    assert pe[3, 0] == torch.sin(torch.tensor(3.0))
    torch.manual_seed(0)
    block = AttentionBlock(8, heads=2).eval()
    q, k = torch.randn(2, 4, 8), torch.randn(2, 6, 8)
    mask = torch.tensor([[True] * 3 + [False] * 3, [False] * 6])
    other = k.clone()
    other[~mask] = 9.0
    out = block(q, k, mask)
    assert torch.allclose(out, block(q, other, mask), atol=1e-6)
    assert torch.isfinite(out).all()  # a query with no valid key gets no NaN
    assert block(q).shape == (2, 4, 8)
