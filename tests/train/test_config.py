import pytest

from swift_pyg.train import ConfigError, load_config
from swift_pyg.train.config import DEFAULTS, parse_override


def test_defaults_files_and_overrides(tmp_path):
    assert load_config()["model"]["name"] == "swift" and load_config()["trainer"] == DEFAULTS["trainer"]
    for name in ("sim", "ngsim"):
        config = load_config(f"configs/{name}.yaml", ["trainer.max_epochs=2", "model.config.pairwise=true",
                                                      "optim.lr=3e-4"])
        assert config["data"]["source"] == name and config["trainer"]["max_epochs"] == 2
        assert config["model"]["config"]["pairwise"] is True and config["optim"]["lr"] == 3e-4
    assert parse_override("a.b=[1, 2]") == {"a": {"b": [1, 2]}}


@pytest.mark.parametrize("override, message", [
    ("trainer.max_epoch=2", "trainer.max_epochs"),
    ("model.config.hiden=8", "model.config.hidden"),
    ("data.window.hzz=5", "data.window.hz"),
    ("model.name=transformer", "unknown model"),
    ("optim", "key.sub=value"),
])
def test_a_key_that_does_not_exist_is_named(override, message):
    with pytest.raises(ConfigError, match=message.replace(".", r"\.")):
        load_config("configs/sim.yaml", [override])


def test_bad_files(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("data: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)
    bad.write_text("trainer:\n  epochs: 3\n")
    with pytest.raises(ConfigError, match="'trainer.epochs' does not exist"):
        load_config(bad)


def test_max_time_formats_a_budget_for_the_trainer():
    from swift_pyg.train.config import max_time
    assert max_time(0.1) == "00:00:00:06" and max_time(90) == "00:01:30:00" and max_time(1500) == "01:01:00:00"
