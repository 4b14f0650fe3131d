import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch_geometric.utils import to_dense_batch

from swift_pyg.dense import dense_batch, scene_slots, to_dense


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(0, 5), min_size=1, max_size=5), st.integers(0, 3))
def test_dense_batch_is_to_dense_batch(sizes, extra_scenes):
    """Scenes of any size, empty ones included (also after the last node), against PyG's to_dense_batch."""
    if sum(sizes) == 0:
        sizes = sizes + [1]
    batch = torch.repeat_interleave(torch.arange(len(sizes)), torch.tensor(sizes))
    x = torch.randn(batch.numel(), 3, 2, requires_grad=True)
    batch_size = len(sizes) + extra_scenes
    dense, mask = dense_batch(x, batch, batch_size)
    reference, reference_mask = to_dense_batch(x, batch, batch_size=batch_size)
    assert torch.equal(dense, reference) and torch.equal(mask, reference_mask)
    grad = torch.randn_like(dense)
    assert torch.equal(torch.autograd.grad(dense, x, grad)[0], torch.autograd.grad(reference, x, grad)[0])


def test_tensors_of_one_batch_share_slots():
    batch = torch.tensor([0, 0, 1, 2, 2, 2])
    slots = scene_slots(batch)
    assert slots.mask.tolist() == [[True, True, False], [True, False, False], [True, True, True]]
    flags = torch.tensor([True, False, True, True, True, False])
    assert to_dense(flags, slots).tolist() == [[True, False, False], [True, False, False], [True, True, False]]
