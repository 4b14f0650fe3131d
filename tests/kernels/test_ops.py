"""The fused kernels as ``torch.library`` custom operators: every call SWIFT's training step makes passes
``torch.library.opcheck`` (schema, fake implementation, autograd registration, tracing), and a Mamba block
compiles with ``fullgraph=True`` (no graph break at a kernel) to the eager outputs and gradients."""

import pytest
import torch

from swift_pyg.kernels import ops
from swift_pyg.models import SWIFT, SWIFTConfig
from swift_pyg.nn.mamba import Mamba

from ..conftest import requires_kernel
from ..models.test_fixed_weights import fixed_batch


@pytest.fixture(scope="module")
def recorded_calls():
    """The arguments of every custom operator call of one SWIFT forward and backward (paper sizes)."""
    calls = {}
    originals = {name: getattr(ops, name) for name in ops.__all__}

    def recorder(name):
        def call(*args):
            calls.setdefault(name, [tuple(a.detach().clone() if torch.is_tensor(a) else a for a in args)])
            return originals[name](*args)

        return call

    with pytest.MonkeyPatch.context() as patch:
        for name in ops.__all__:
            patch.setattr(ops, name, recorder(name))
        torch.manual_seed(0)
        model, batch = SWIFT(SWIFTConfig()), fixed_batch()
        model.loss(batch, model(batch))["total"].backward()
    return calls


@requires_kernel
@pytest.mark.parametrize("name", ops.__all__)
def test_every_operator_passes_the_library_checks(recorded_calls, name):
    assert name in recorded_calls, f"SWIFT's training step never called {name}"
    torch.library.opcheck(getattr(ops, name), recorded_calls[name][0])


@requires_kernel
def test_a_mamba_block_compiles_without_a_graph_break():
    torch.manual_seed(0)
    block = Mamba(16)
    x = torch.randn(3, 9, 16, requires_grad=True)
    mask = torch.ones(3, 9, dtype=torch.bool)
    mask[0, :4] = False
    compiled = torch.compile(block, fullgraph=True)
    out = compiled(x, mask)
    (gx,) = torch.autograd.grad(out.square().sum(), x)
    ref = block(x, mask)
    (gx_ref,) = torch.autograd.grad(ref.square().sum(), x)
    torch.testing.assert_close(out, ref)
    torch.testing.assert_close(gx, gx_ref)
