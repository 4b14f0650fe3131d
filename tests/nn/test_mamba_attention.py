import math

import pytest
import torch

from swift_pyg.nn import AttentionBlock, BiMamba, Mamba, positional_encoding, selective_scan, torch_selective_scan
from swift_pyg.nn.attention import FUSED_QUERIES, scene_rows
from swift_pyg.nn.fused import FusedAttention, FusedMambaInner, FusedScan

from ..conftest import kernel_or_not, requires_kernel, use_kernels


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


def scan_inputs(dtype=torch.float64, shape=(2, 7, 3, 4), seed=0):
    bt, length, e, n = shape
    g = torch.Generator().manual_seed(seed)
    u, delta = torch.randn(bt, length, e, generator=g, dtype=dtype), torch.rand(bt, length, e, generator=g, dtype=dtype)
    delta[0, 2] = 0.0  # a masked step
    A = -torch.rand(e, n, generator=g, dtype=dtype) * 2
    B, C = torch.randn(bt, length, n, generator=g, dtype=dtype), torch.randn(bt, length, n, generator=g, dtype=dtype)
    return u, delta, A, B, C, torch.randn(e, generator=g, dtype=dtype)


@pytest.mark.parametrize("scan", [selective_scan, torch_selective_scan])
def test_selective_scan_equals_the_sequential_recurrence(scan):
    inputs = scan_inputs()
    assert torch.allclose(scan(*inputs), naive_scan(*inputs), atol=1e-12)


def scan_options(dtype=torch.float64, shape=(2, 7, 3, 4), seed=3):
    """z, delta_bias and a mask with a gap and a masked first step, for the mamba_ssm-style options."""
    bt, length, e, _ = shape
    g = torch.Generator().manual_seed(seed)
    mask = torch.ones(bt, length, dtype=torch.bool)
    mask[0, 2:4] = False
    mask[-1, 0] = False
    return torch.randn(bt, length, e, generator=g, dtype=dtype), torch.randn(e, generator=g, dtype=dtype), mask


def test_scan_options_are_the_plain_scan_of_prepared_inputs():
    u, delta, A, B, C, D = scan_inputs()
    z, bias, mask = scan_options()
    y = torch_selective_scan(u, delta, A, B, C, D, z, bias, mask, delta_softplus=True)
    keep = mask.unsqueeze(-1).double()
    step = torch.nn.functional.softplus(delta + bias) * keep
    expected = naive_scan(u * keep, step, A, B, C, D) * torch.nn.functional.silu(z) * keep
    assert torch.allclose(y, expected, atol=1e-12)


@requires_kernel
@pytest.mark.parametrize(
    "options, reverse",
    [(False, False), (True, False), (True, True)],
    ids=["plain", "z, bias, mask, softplus", "all, reverse"],
)
@pytest.mark.parametrize("channels", [64, 72], ids=["channels in blocks of 16", "a remainder"])
def test_fused_scan_gradients(options, reverse, channels):
    def extra(dtype, shape):
        if not options:
            return [None, None, None, False, reverse]
        z, bias, mask = scan_options(dtype, shape)
        return [z.requires_grad_(), bias.requires_grad_(), mask, True, reverse]

    inputs = [t.requires_grad_() for t in scan_inputs()]
    assert torch.autograd.gradcheck(FusedScan.apply, inputs + extra(torch.float64, (2, 7, 3, 4)))
    # float32 at about a model's sizes agrees with the PyTorch scan, values and gradients (64 channels: the
    # register-blocked passes; 72: the vectorised decays and their remainder)
    shape = (5, 28, channels, 8)
    inputs = [t.requires_grad_() for t in scan_inputs(torch.float32, shape, seed=1)]
    args = inputs + extra(torch.float32, shape)
    differentiable = [t for t in args if isinstance(t, torch.Tensor) and t.requires_grad]
    grad = torch.randn(5, 28, channels, generator=torch.Generator().manual_seed(2))
    fused = FusedScan.apply(*args)
    sequences = (0, 1, 3, 4, 6, 8)  # u, delta, B, C, z, mask: reverse is the scan of their time flip
    flipped = [a.flip(1) if reverse and i in sequences and a is not None else a for i, a in enumerate(args[:-1])]
    reference = torch_selective_scan(*flipped)
    reference = reference.flip(1) if reverse else reference
    assert torch.allclose(fused, reference, atol=1e-5)
    for a, b in zip(
        torch.autograd.grad(fused, differentiable, grad), torch.autograd.grad(reference, differentiable, grad)
    ):
        assert torch.allclose(a, b, rtol=1e-4, atol=1e-4)


def test_causal_conv_is_the_padded_conv1d():
    torch.manual_seed(0)
    block = Mamba(6, d_state=4).double()
    u = torch.randn(3, 9, 12, dtype=torch.float64)
    reference = block.conv(u.transpose(1, 2))[..., :9].transpose(1, 2)
    assert torch.allclose(block.causal_conv(u), reference, atol=1e-12)


@requires_kernel
@pytest.mark.parametrize("reverse", [False, True])
def test_fused_mamba_inner_is_the_block_of_separate_operations(reverse, monkeypatch):
    torch.manual_seed(0)
    block = Mamba(6, d_state=4, reverse=reverse).double()
    x = torch.randn(3, 9, 6, dtype=torch.float64, requires_grad=True)
    mask = torch.ones(3, 9, dtype=torch.bool)
    mask[0, 2:4] = False
    mask[2, 0] = False
    weights = (
        block.conv.weight.squeeze(1),
        block.conv.bias,
        block.x_proj.weight,
        block.dt_proj.weight,
        block.dt_proj.bias,
        -torch.exp(block.A_log),
        block.D,
    )
    assert torch.autograd.gradcheck(
        lambda xz, *w: FusedMambaInner.apply(xz, *w, mask, reverse),
        (block.in_proj(x).detach().requires_grad_(), *weights),
    )
    grad = torch.randn(3, 9, 12, dtype=torch.float64)
    used = [x] + [p for name, p in block.named_parameters() if not name.startswith("out_proj")]
    results = []
    for kernel in (True, False):
        use_kernels(kernel, monkeypatch)
        y = block.gated_scan(x * mask.unsqueeze(-1), mask)
        results.append((y, torch.autograd.grad(y, used, grad)))
    (fused, fused_grads), (reference, reference_grads) = results
    assert torch.allclose(fused, reference, atol=1e-12)
    assert all(torch.allclose(a, b, atol=1e-12) for a, b in zip(fused_grads, reference_grads))


@kernel_or_not
def test_a_reverse_mamba_is_the_block_over_the_flipped_sequence(kernel, monkeypatch):
    use_kernels(kernel, monkeypatch)
    torch.manual_seed(0)
    ahead, back = Mamba(8, d_state=4).double(), Mamba(8, d_state=4, reverse=True).double()
    back.load_state_dict(ahead.state_dict())
    x = torch.randn(3, 10, 8, dtype=torch.float64)
    mask = torch.ones(3, 10, dtype=torch.bool)
    mask[0, :3] = False
    mask[1, 4:6] = False
    assert torch.allclose(back(x, mask), ahead(x.flip(1), mask.flip(1)).flip(1), atol=1e-12)


@requires_kernel
def test_mixed_precision_runs_the_fused_kernels_in_float32(monkeypatch):
    calls = []
    original = FusedMambaInner.apply
    monkeypatch.setattr(FusedMambaInner, "apply", lambda *a: calls.append(1) or original(*a))
    torch.manual_seed(0)
    block = BiMamba(16, d_state=4)
    x = torch.randn(6, 12, 16)
    reference = block(x)
    calls.clear()
    with torch.autocast("cpu", dtype=torch.bfloat16):
        mixed = block(x)
    assert len(calls) == 2  # both directions, fused
    assert torch.allclose(mixed.float(), reference, atol=0.1) and (mixed.float() - reference).abs().mean() < 0.02
    mixed.float().sum().backward()
    assert all(torch.isfinite(p.grad).all() for p in block.parameters())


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
    # only the first steps: the same values as the full output's
    assert torch.allclose(block(x, mask, first=3), block(x, mask)[:, :3], atol=1e-12)


def test_bimamba_is_the_merge_of_its_blocks_outputs():
    torch.manual_seed(3)
    block = BiMamba(8, d_state=4).double()
    x = torch.randn(2, 9, 8, dtype=torch.float64, requires_grad=True)
    mask = torch.rand(2, 9, generator=torch.Generator().manual_seed(4)) > 0.2
    ahead, back = block.forward_block(x, mask), block.backward_block(x, mask)
    reference = block.norm(x + block.merge(torch.cat((ahead, back), -1))) * mask.unsqueeze(-1)
    out = block(x, mask)
    assert torch.allclose(out, reference, atol=1e-12)
    grad = torch.randn_like(out)
    inputs = [x, *block.parameters()]
    for a, b in zip(torch.autograd.grad(out, inputs, grad), torch.autograd.grad(reference, inputs, grad)):
        assert torch.allclose(a, b, atol=1e-10)


@pytest.mark.parametrize("directions", [2, 1])
@kernel_or_not
def test_bimamba_with_last_steps_is_its_output(directions, kernel, monkeypatch):
    """A few rows' sequences and every row's last step: the values and gradients of the whole output's."""
    use_kernels(kernel, monkeypatch)
    torch.manual_seed(5)
    block = BiMamba(16, d_state=4, expand=1, directions=directions)
    x = torch.randn(7, 9, 16, requires_grad=True)
    mask = torch.rand(7, 9, generator=torch.Generator().manual_seed(6)) > 0.3
    mask[:, -1] = True  # the last step observed, as SWIFT's t0
    rows = torch.tensor([True, False, False, True, False, True, False])
    sequences, last = block(x, mask, rows=rows)
    out = block(x, mask)
    torch.testing.assert_close(sequences, out[rows], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(last, out[:, -1], rtol=1e-5, atol=1e-6)
    g_seq, g_last = torch.randn_like(sequences), torch.randn_like(last)
    inputs = [x, *block.parameters()]
    got = torch.autograd.grad((sequences * g_seq).sum() + (last * g_last).sum(), inputs)
    full = torch.zeros_like(out)
    full[rows] = g_seq
    full[:, -1] += g_last
    expected = torch.autograd.grad((out * full).sum(), inputs)
    for a, b in zip(got, expected, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("ffn", [0, 4])
def test_keys_shared_per_scene_equal_keys_per_query_row(ffn):
    torch.manual_seed(0)
    block = AttentionBlock(8, heads=2, key_positional=False, ffn=ffn).eval()
    batch = torch.tensor([0, 0, 0, 1, 2, 2])  # scene 1 has no valid key
    query, keys = torch.randn(6, 5, 8), torch.randn(3, 4, 8)
    key_mask = torch.tensor([[True, True, False, True], [False] * 4, [True, False, False, False]])
    shared = block(query, keys, key_mask, batch)
    assert torch.allclose(shared, block(query, keys[batch], key_mask[batch]), atol=1e-6)
    assert torch.isfinite(shared).all() and (block.ffn is None) == (ffn == 0)


@kernel_or_not
@pytest.mark.parametrize("order", ["scenes in turn", "interleaved"])
def test_training_on_keys_shared_per_scene_is_training_on_keys_per_query_row(order, kernel, monkeypatch):
    """Training reads the scene's keys in place where a batch lists its scenes in turn (the fused kernel with the
    scenes' rows), and gathers them per row where not: outputs and every gradient are those of gathered keys."""
    use_kernels(kernel, monkeypatch)
    torch.manual_seed(0)
    block = AttentionBlock(8, heads=2, key_positional=False, ffn=0)
    batch = torch.tensor([0, 0, 0, 1, 3, 3] if order == "scenes in turn" else [3, 0, 1, 0, 3, 0])
    query, keys = torch.randn(6, 5, 8, requires_grad=True), torch.randn(4, 4, 8, requires_grad=True)
    # scene 1 has no valid key, scene 2 no query row
    key_mask = torch.tensor([[True, True, False, True], [False] * 4, [True] * 4, [True, False, False, False]])
    shared = block(query, keys, key_mask, batch)
    gathered = block(query, keys[batch], key_mask[batch])
    assert torch.allclose(shared, gathered, atol=1e-6) and (shared[batch == 1] == block.norm1(query[batch == 1])).all()
    grad = torch.randn_like(shared)
    inputs = [query, keys, *block.parameters()]
    for a, b in zip(torch.autograd.grad(shared, inputs, grad), torch.autograd.grad(gathered, inputs, grad)):
        assert torch.allclose(a, b, atol=1e-5)


def test_scene_rows_are_offsets_of_scenes_listed_in_turn():
    assert scene_rows(torch.tensor([0, 0, 0, 1, 3, 3]), 4).tolist() == [0, 3, 4, 4, 6]
    assert scene_rows(torch.tensor([3, 0, 1, 0, 3, 0]), 4) is None


@requires_kernel
def test_fused_attention_over_scene_rows_gradients():
    """With ``rows``, the query rows of each key row (a scene's agents) attend to its keys: the values and exact
    gradients of the keys gathered per query row, and the key gradients summed per scene."""
    g = torch.Generator().manual_seed(1)
    query = torch.randn(5, 3, 8, generator=g, dtype=torch.float64, requires_grad=True)
    key, value = (torch.randn(4, 19, 8, generator=g, dtype=torch.float64, requires_grad=True) for _ in range(2))
    keep = torch.rand(4, 19, generator=g) > 0.3
    keep[2] = False  # a scene with no key gives its rows zeros
    rows = torch.tensor([0, 2, 2, 3, 5])  # scene 1 has no query row
    assert torch.autograd.gradcheck(FusedAttention.apply, (query, key, value, keep, 2, rows))
    scene = torch.tensor([0, 0, 2, 3, 3])
    out = FusedAttention.apply(query, key, value, keep, 2, rows)
    assert torch.allclose(out, FusedAttention.apply(query, key[scene], value[scene], keep[scene], 2), atol=1e-12)
    assert (out[2] == 0).all()
    with pytest.raises(RuntimeError, match="rows must run from 0 to the 5 query rows"):
        FusedAttention.apply(query, key, value, keep, 2, torch.tensor([0, 2, 2, 3, 4]))


@kernel_or_not
@pytest.mark.parametrize("queries", [5, FUSED_QUERIES + 1], ids=["short", "long"])
@pytest.mark.parametrize("same_key_value", [False, True])
def test_attend_is_multihead_attention(same_key_value, queries, kernel, monkeypatch):
    """Training with short query blocks takes the fused kernel where it is available, else flash attention."""
    use_kernels(kernel, monkeypatch)
    torch.manual_seed(0)
    block = AttentionBlock(8, heads=2)
    query, key = torch.randn(3, queries, 8, requires_grad=True), torch.randn(3, 4, 8, requires_grad=True)
    value = key if same_key_value else torch.randn(3, 4, 8, requires_grad=True)
    padding = torch.tensor([[False, True, False, True], [False] * 4, [True, True, True, False]])
    ours = block.attend(query, key, value, padding)
    reference = block.attention(query, key, value, key_padding_mask=padding, need_weights=False)[0]
    assert torch.allclose(ours, reference, atol=1e-6)
    grad = torch.randn_like(ours)
    inputs = [query, key] + ([] if same_key_value else [value]) + list(block.attention.parameters())
    for a, b in zip(torch.autograd.grad(ours, inputs, grad), torch.autograd.grad(reference, inputs, grad)):
        assert torch.allclose(a, b, atol=1e-5)


@requires_kernel
def test_fused_attention_gradients_and_masks():
    g = torch.Generator().manual_seed(0)
    query, key, value = (
        torch.randn(3, n, 8, generator=g, dtype=torch.float64, requires_grad=True) for n in (4, 19, 19)
    )
    keep = torch.rand(3, 19, generator=g) > 0.3  # 19 keys: the kernel pads them to 32
    keep[1] = False  # a batch row with no key gets zeros
    assert torch.autograd.gradcheck(FusedAttention.apply, (query, key, value, keep, 2))
    out = FusedAttention.apply(query, key, value, keep, 2)
    split = lambda t: t.view(3, t.size(1), 2, 4).transpose(1, 2)  # noqa: E731
    mask = keep.clone()
    mask[1] = True  # any keys: the reference row is zeroed below
    reference = torch.nn.functional.scaled_dot_product_attention(
        split(query), split(key), split(value), attn_mask=mask[:, None, None, :]
    )
    reference = reference.transpose(1, 2).reshape(3, 4, 8) * keep.any(1)[:, None, None]
    assert torch.allclose(out, reference, atol=1e-12) and (out[1] == 0).all()
    half = FusedAttention.apply(*(t.detach().bfloat16() for t in (query, key, value)), keep, 2)
    assert half.dtype == torch.bfloat16 and torch.allclose(half.double(), out, atol=0.05)


@requires_kernel
def test_fused_attention_in_float32_register_blocks_is_the_float64_result():
    """Heads of 16 channels and blocks of queries and keys of every size the float32 kernel blocks rows in (8, 4
    and single rows): its values and gradients are those of the float64 kernel, within float32 rounding."""
    g = torch.Generator().manual_seed(2)
    query = torch.randn(13, 3, 32, generator=g, dtype=torch.float64)
    key, value = (torch.randn(3, 21, 32, generator=g, dtype=torch.float64) for _ in range(2))
    keep = torch.rand(3, 21, generator=g) > 0.2
    rows, grad = torch.tensor([0, 11, 11, 13]), torch.randn(13, 3, 32, generator=g, dtype=torch.float64)
    results = []
    for dtype in (torch.float64, torch.float32):
        inputs = [t.to(dtype).requires_grad_() for t in (query, key, value)]
        out = FusedAttention.apply(*inputs, keep, 2, rows)
        results.append([out, *torch.autograd.grad(out, inputs, grad.to(dtype))])
    for exact, single in zip(*results, strict=True):
        assert single.dtype == torch.float32 and torch.allclose(single.double(), exact, atol=2e-5)


def test_precomputed_positional_encodings():
    from swift_pyg.nn.attention import PE_STEPS

    block = AttentionBlock(8, heads=2)
    for length in (5, PE_STEPS, PE_STEPS + 3):
        x = torch.randn(2, length, 8)
        assert torch.allclose(block.encoded(x), x + positional_encoding(length, 8), atol=1e-6)
    assert not any("pe" in key.split(".") for key in block.state_dict())  # checkpoints are unchanged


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
