"""SWIFT after its stages became modules computes what the inline version of checkpoint format 1 computed."""

from pathlib import Path

import torch
from torch_geometric.data import Batch

from swift_pyg.models import SWIFT, SWIFTConfig
from swift_pyg.models.swift import FORMAT1_FIELDS, upgrade_format1

FIXTURE = Path(__file__).parent / "fixtures" / "swift_format1.pt"


def fixture_model_and_batch():
    saved = torch.load(FIXTURE, weights_only=False)
    config = {k: v for k, v in saved["config"].items() if k not in ("alpha", "beta", "varphi")}
    # format 1: no e_ii in E_le, PE in the hybrid decoder
    config.update(protocol="highway", **FORMAT1_FIELDS)
    model = SWIFT(SWIFTConfig(**config)).eval()
    model.load_state_dict(upgrade_format1(saved["state_dict"], model.config.graph))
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


def write_format1_checkpoint(path):
    """A Lightning checkpoint as format 1 wrote it: SWIFT's stages inline, graph settings and the protocol in
    the model's configuration and the run's data section."""
    saved = torch.load(FIXTURE, weights_only=False)
    run_config = {
        "seed": 0,
        "data": {
            "source": "sim",
            "raw": None,
            "root": "data/sim",
            "minutes": 10.0,
            "window": {"hz": 5.0, "hist_sec": 3.0, "fut_sec": 5.0, "stride_sec": 1.0},
            "per_regime_graph": True,
            "varphi": 2.0,
            "batch_size": 32,
            "num_workers": 0,
        },
        "model": {"name": "swift", "config": {**saved["config"], "loss_weights": [1.0, 0.5, 0.5]}},
        "optim": {"lr": 1e-3, "weight_decay": 1e-2, "warmup": 0.1},
        "trainer": {
            "max_epochs": 30,
            "max_time": None,
            "accelerator": "auto",
            "devices": 1,
            "num_nodes": 1,
            "gradient_clip_val": 1.0,
            "precision": "32-true",
            "patience": 5,
            "limit_train_batches": None,
            "limit_val_batches": None,
            "checkpoint_every_n_steps": None,
            "progress_bar": True,
        },
    }
    hparams = {
        "model": "swift",
        "model_config": saved["config"],
        "horizon": 25,
        "dt": 0.2,
        "lr": 1e-3,
        "weight_decay": 1e-2,
        "warmup": 0.1,
        "k": None,
        "run_config": run_config,
    }
    torch.save(
        {"hyper_parameters": hparams, "state_dict": {f"model.{k}": v for k, v in saved["state_dict"].items()}}, path
    )
    return saved


def test_a_format1_checkpoint_loads_through_the_key_remap(tmp_path):
    from swift_pyg.train import load_model

    saved = write_format1_checkpoint(tmp_path / "old.ckpt")
    model, hparams = load_model(tmp_path / "old.ckpt")
    assert hparams["protocol"] == "highway" and hparams["graph"]["varphi"] == 2.0 and model.graph.varphi == 2.0
    config = hparams["run_config"]
    assert config["graph"]["per_regime"] and config["data"]["options"] == {"minutes": 10.0}
    assert "varphi" not in config["data"] and "hz" not in config["data"]["window"]
    with torch.no_grad():
        out = model(Batch(**saved["batch"]))
    torch.testing.assert_close(out.trajectory, saved["expected"]["trajectory"], rtol=1e-5, atol=1e-5)


def test_a_newer_format_names_both_versions(tmp_path):
    import pytest

    from swift_pyg.train import load_model

    write_format1_checkpoint(tmp_path / "old.ckpt")
    state = torch.load(tmp_path / "old.ckpt", weights_only=False)
    state["swift_pyg_format"] = 99
    torch.save(state, tmp_path / "new.ckpt")
    with pytest.raises(ValueError, match="has format 99; this swift_pyg reads formats 1 to 3"):
        load_model(tmp_path / "new.ckpt")


def test_format2_swift_keeps_l_c_on_the_probabilities_it_trained_with(tmp_path):
    """Format 2 predates L_c on the thresholded E_le: a SWIFT checkpoint of it whose configuration does not name
    interaction_loss_on computed L_c on the probabilities, and loads so; format 3 takes today's default."""
    from swift_pyg.train import load_model

    write_format1_checkpoint(tmp_path / "old.ckpt")
    model, hparams = load_model(tmp_path / "old.ckpt")
    assert model.config.interaction_loss_on == "probability"
    hparams["model_config"] = {k: v for k, v in hparams["model_config"].items() if k != "interaction_loss_on"}
    state = {f"model.{k}": v for k, v in model.state_dict().items()}
    for version, expected in ((2, "probability"), (3, "e_le")):
        torch.save({"hyper_parameters": hparams, "state_dict": state, "swift_pyg_format": version}, tmp_path / "c.ckpt")
        assert load_model(tmp_path / "c.ckpt")[0].config.interaction_loss_on == expected
