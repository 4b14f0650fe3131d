"""SWIFT after its stages became modules computes what the inline version of checkpoint format 1 computed."""

from pathlib import Path

import torch
from torch_geometric.data import Batch

from swift_pyg.models import SWIFT, SWIFTConfig
from swift_pyg.models.swift import upgrade_format1

FIXTURE = Path(__file__).parent / "fixtures" / "swift_format1.pt"


def fixture_model_and_batch():
    saved = torch.load(FIXTURE, weights_only=False)
    config = {k: v for k, v in saved["config"].items() if k not in ("alpha", "beta", "varphi")}
    config["protocol"] = "highway"
    model = SWIFT(SWIFTConfig(**config)).eval()
    model.load_state_dict(upgrade_format1(saved["state_dict"]))
    batch = Batch(**saved["batch"])
    return model, batch, saved["expected"]


def test_format1_weights_give_the_same_outputs():
    model, batch, expected = fixture_model_and_batch()
    with torch.no_grad():
        out = model(batch)
        loss = model.loss(batch, out)["total"]
    for name in ("trajectory", "scale", "prob", "params"):
        torch.testing.assert_close(getattr(out, name), expected[name], rtol=1e-5, atol=1e-5)
    assert torch.equal(out.edge_index, expected["edge_index"])
    torch.testing.assert_close(loss, expected["loss"], rtol=1e-5, atol=1e-5)
