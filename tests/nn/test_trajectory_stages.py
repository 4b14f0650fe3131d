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


def changed(fn, before: torch.Tensor, tensor: torch.Tensor, index) -> torch.Tensor:
    """``fn()`` after ``tensor[index]`` moved by 5, minus ``before`` (``tensor`` restored)."""
    saved = tensor[index].clone()
    tensor[index] += 5.0
    try:
        with torch.no_grad():
            return fn() - before
    finally:
        tensor[index] = saved


def test_the_static_encoder_reads_its_scenes_valid_keys_and_its_observed_steps():
    """Q_s of an agent follows the valid keys of its own scene (F_r) and its own observed history steps only, and
    is zero at its missing steps."""
    q_s, mask, _, keys, key_mask, batch = inputs()
    encoder = StaticEncoder(8, heads=2).eval()
    run = lambda: encoder(q_s, mask, keys, key_mask, batch)  # noqa: E731
    with torch.no_grad():
        out = run()
    assert (out[~mask] == 0).all() and (out[mask] != 0).any(-1).all()
    moved = changed(run, out, keys, (1, 0))  # a valid key of scene 1
    assert (moved[batch == 0] == 0).all() and (moved[batch == 1].abs() > 1e-4).any(-1).any(-1).all()
    assert (changed(run, out, keys, (1, 2)) == 0).all()  # scene 1 has two agents: its third key slot is padding
    assert (changed(run, out, q_s, (0, 1)) == 0).all()  # a missing step of agent 0
    moved = changed(run, out, q_s, (1, 5))  # an observed step of agent 1: its own steps, before and after (BiMamba)
    assert (moved[[0, 2, 3, 4]] == 0).all() and (moved[1, :5].abs() > 1e-4).any() and (moved[1, 6:].abs() > 1e-4).any()


def test_the_dynamic_encoder_reads_its_scenes_keys_and_mixes_the_modes():
    """Eq. dynamic: the K mode queries of an agent attend to its scene's interaction features, then to each
    other."""
    _, _, q_d, keys, key_mask, batch = inputs()
    encoder = DynamicEncoder(8, heads=2).eval()
    run = lambda: encoder(q_d, keys, key_mask, batch)  # noqa: E731
    with torch.no_grad():
        out = run()
    moved = changed(run, out, keys, (0, 2))  # a key of scene 0
    assert (moved[batch == 1] == 0).all() and (moved[batch == 0].abs() > 1e-4).any(-1).all()
    assert (changed(run, out, keys, (1, 2)) == 0).all()  # padding
    moved = changed(run, out, q_d, (2, 0))  # mode 0 of agent 2: the self-attention carries it to its other modes
    assert (moved[[0, 1, 3, 4]] == 0).all() and (moved[2, 1:].abs() > 1e-4).any(-1).all()


@pytest.mark.parametrize("fusion", ["attention", "concat", "add"])
def test_the_hybrid_decoder_reads_the_observed_static_queries_and_every_mode(fusion):
    """Eqs. hybrid1-hybrid3: F_m of an agent follows its static queries at observed steps (not at missing ones)
    and every one of its dynamic queries; agents are decoded apart."""
    q_s, mask, q_d, *_ = inputs()
    decoder = HybridDecoder(8, modes=6, fusion=fusion, heads=2).eval()
    run = lambda: decoder(q_d, q_s, mask)  # noqa: E731
    with torch.no_grad():
        out = run()
    assert (changed(run, out, q_s, (0, 2)) == 0).all()  # a missing step of agent 0
    moved = changed(run, out, q_s, (0, 15))  # t0 of agent 0, read by every fusion
    assert (moved[1:] == 0).all() and (moved[0].abs() > 1e-4).any(-1).all()
    moved = changed(run, out, q_d, (3, 5))  # the last mode of agent 3 reaches its first through the self-attention
    assert (moved[[0, 1, 2, 4]] == 0).all() and (moved[3].abs() > 1e-4).any(-1).all()
