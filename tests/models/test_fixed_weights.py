"""SWIFT's outputs, losses and gradients on fixed weights and a fixed batch stay what they were when the reference
was written (``fixtures/swift_fixed_outputs.pt``): a speed-up must not change what the model computes.

The weights are a function of each parameter's name and shape (:func:`fixed_weights`), not of the order the
modules are built in; the batch is drawn from a seeded generator. Write the reference again only for a change that
is meant to change the outputs (and say so in the CHANGELOG): ``python -m tests.models.test_fixed_weights``.
"""

import zlib
from pathlib import Path

import torch
from torch_geometric.data import Batch, Data

from swift_pyg.edges import knn_edges
from swift_pyg.models import SWIFT, SWIFTConfig

from ..conftest import kernel_or_not, use_kernels

FIXTURE = Path(__file__).parent / "fixtures" / "swift_fixed_outputs.pt"
TOLERANCE = {"rtol": 1e-5, "atol": 1e-5}


def fixed_weights(model: torch.nn.Module) -> torch.nn.Module:
    """Every parameter drawn from a generator seeded by its name: matrices U(+-1/sqrt(fan_in)), vectors near 1
    (norm weights, Mamba's D) or near 0 (biases)."""
    with torch.no_grad():
        for name, p in model.named_parameters():
            g = torch.Generator().manual_seed(zlib.crc32(name.encode()))
            u = torch.rand(p.shape, generator=g) * 2 - 1
            if p.dim() >= 2:
                p.copy_(u / p[0].numel() ** 0.5)
            else:
                p.copy_((0.0 if name.endswith("bias") else 1.0) + 0.1 * u)
    return model


def fixed_batch() -> Batch:
    """Three highway scenes of 12, 7 and 2 agents, some history steps unobserved, E_op the 2 nearest."""
    g = torch.Generator().manual_seed(7)
    scenes = []
    for n in (12, 7, 2):
        lane = torch.randint(0, 3, (n,), generator=g).float()
        start = torch.stack((torch.rand(n, generator=g) * 90 - 45, lane * 3.7 - 3.7), -1)
        speed = torch.stack((12 + 8 * torch.rand(n, generator=g), 0.2 * torch.randn(n, generator=g)), -1)
        accel = torch.stack((0.8 * torch.randn(n, generator=g), torch.zeros(n)), -1)
        t = torch.arange(-15, 26, dtype=torch.float)[None, :, None] * 0.2
        track = start[:, None] + speed[:, None] * t + 0.5 * accel[:, None] * t**2
        velocity = speed[:, None] + accel[:, None] * t
        x_mask = torch.ones(n, 16, dtype=torch.bool)
        x_mask[1::3, :5] = False  # late arrivals
        x = torch.cat((track[:, :16], velocity[:, :16]), -1) * x_mask[..., None]
        pos = track[:, 15]
        scenes.append(Data(x=x, x_mask=x_mask, pos=pos, y=track[:, 16:], y_mask=torch.ones(n, 25, dtype=torch.bool),
                           target_mask=torch.arange(n) % 2 == 0, dt=0.2, edge_index=knn_edges(pos, k=min(2, n - 1)),
                           regime=torch.tensor([n % 3]), window_length=torch.tensor([100.0]),
                           lane_count=torch.tensor([3]), num_nodes=n))  # fmt: skip
    return Batch.from_data_list(scenes)


def compute(scored_only: bool = False) -> dict:
    """Outputs, loss terms and the gradient norm of every stage module on the fixed weights and batch; with
    ``scored_only`` the scored agents alone decoded, as training decodes them."""
    torch.manual_seed(0)
    model = fixed_weights(SWIFT(SWIFTConfig()))
    with torch.no_grad():  # the learner's logits up, so that E_le keeps most candidates (none near gamma)
        model.learner.head.lins[-1].bias.fill_(1.0)
    batch = fixed_batch()
    out = model(batch, agents=batch.target_mask if scored_only else None)
    losses = model.loss(batch, out)
    losses["total"].backward()
    grads = {
        name: torch.stack([p.grad.norm() for p in child.parameters() if p.grad is not None]).norm()
        for name, child in model.named_children()
        if any(p.grad is not None for p in child.parameters())
    }
    result = {f"out.{k}": v for k, v in out._asdict().items() if v is not None}
    result.update({f"loss.{k}": v for k, v in losses.items()})
    result.update({f"grad.{k}": v for k, v in grads.items()})
    return {k: v.detach() for k, v in result.items()}


@kernel_or_not
def test_outputs_losses_and_gradients_are_the_references(kernel, monkeypatch):
    use_kernels(kernel, monkeypatch)
    reference = torch.load(FIXTURE)
    got = compute()
    assert set(got) == set(reference)
    assert reference["out.edge_index"].size(1) > fixed_batch().num_nodes, "E_le holds learned edges, not loops only"
    # the reference was written with the fused kernels; PyTorch's operations sum in another order
    tolerance = TOLERANCE if kernel else {"rtol": 1e-4, "atol": 1e-4}
    for key, value in reference.items():
        if value.is_floating_point():
            torch.testing.assert_close(got[key], value, **tolerance, msg=lambda m, k=key: f"{k}: {m}")
        else:
            assert torch.equal(got[key], value), key


def test_decoding_the_scored_agents_alone_gives_their_references():
    """Training decodes only the scored agents: their modes, the loss and every gradient are the full pass's."""
    reference, got, t = torch.load(FIXTURE), compute(scored_only=True), fixed_batch().target_mask
    assert torch.equal(got.pop("out.agents"), t) and t.sum() < t.numel()
    assert set(got) == set(reference)
    for key, value in reference.items():
        if key in ("out.trajectory", "out.scale", "out.prob"):
            value = value[t]
        if value.is_floating_point():
            torch.testing.assert_close(got[key], value, **TOLERANCE, msg=lambda m, k=key: f"{k}: {m}")
        else:
            assert torch.equal(got[key], value), key


if __name__ == "__main__":
    torch.save(compute(), FIXTURE)
    print(f"wrote {FIXTURE}")
