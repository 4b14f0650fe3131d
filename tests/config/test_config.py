import pytest

from swift_pyg.config import DEFAULTS, ConfigError, load_config, parse_override, protocol, window_config
from swift_pyg.config.named import MODELS_DIR, named_configs
from swift_pyg.config.resolve import data_root
from swift_pyg.config.settings import run_settings
from swift_pyg.data import DATASETS


def test_defaults_files_and_overrides(tmp_path):
    assert load_config()["model"]["name"] == "swift" and load_config()["trainer"] == DEFAULTS["trainer"]
    for name in ("sim", "ngsim", "nuscenes"):
        config = load_config(name, ["trainer.max_epochs=2", "model.config.ablations.pairwise=true", "optim.lr=3e-4"])
        assert config["data"]["source"] == name and config["trainer"]["max_epochs"] == 2
        assert config["model"]["config"]["ablations"]["pairwise"] is True and config["optim"]["lr"] == 3e-4
    assert parse_override("a.b=[1, 2]") == {"a": {"b": [1, 2]}}


@pytest.mark.reliability("values", "clear error")
@pytest.mark.parametrize(
    "override, message",
    [
        ("trainer.max_epoch=2", "trainer.max_epochs"),
        ("model.config.architecture.hiden=8", "model.config.architecture.hidden"),
        ("model.config.hidden=8", "it is 'model.config.architecture.hidden'"),  # SWIFT's fields are grouped
        ("data.window.stride=2", "data.window.stride_sec"),
        ("graph.varfi=2", "graph.varphi"),
        ("graph.schedule.iteration=5", "graph.schedule.iterations"),
        ("protocol=motorway", "unknown protocol 'motorway'"),
        ("data.options.minute=1", "'data.options.minute': dataset 'sim' takes the options"),
        ("model.name=transformer", "unknown model"),
        ("data.window.neighbour_range=0", "'data.window': WindowConfig.neighbour_range must be a positive number"),
        ("data.batch_size=abc", "'data.batch_size': 'abc' is not a whole number"),
        ("trainer.max_epochs=-1", "'trainer.max_epochs': -1 is less than 1"),
        ("seed=abc", "'seed': 'abc' is not a whole number"),
        ("trainer.progress_bar=3", "'trainer.progress_bar': 3 is not true or false"),
        ("optim.lr=fast", "'optim.lr': 'fast' is not a number"),
        ("model.config.architecture.modes=0", "'model.config': SWIFTArchitecture.modes must be a whole number >= 1"),
        ("model.config.architecture.hidden=abc", "SWIFTArchitecture.hidden must be a whole number >= 1, got 'abc'"),
        ("model.config.loss.loss_weights=[1,2]", "SWIFTLoss.loss_weights must be \\(lambda_a, lambda_b, lambda_c\\)"),
        ("optim", "key.sub=value"),
    ],
)
def test_a_key_that_does_not_exist_is_named(override, message):
    with pytest.raises(ConfigError, match=message.replace(".", r"\.")):
        load_config("sim", [override])


@pytest.mark.reliability("values", "clear error")
def test_bad_files(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("data: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)
    bad.write_text("trainer:\n  epochs: 3\n")
    with pytest.raises(
        ConfigError,
        match="'trainer.epochs' is neither swift_pyg's nor a Lightning Trainer argument \\(did you mean "
        "'trainer.max_epochs'",
    ):
        load_config(bad)


def test_max_time_formats_a_budget_for_the_trainer():
    from swift_pyg.config import max_time

    assert max_time(0.1) == "00:00:00:06" and max_time(90) == "00:01:30:00" and max_time(1500) == "01:01:00:00"


@pytest.mark.parametrize("key", ["data.varphi=2", "model.config.alpha=0.3", "data.minutes=2", "data.window.hz=10"])
def test_a_key_of_no_section_is_an_error_naming_it(key):
    """No aliases before 1.0: a key the schema does not have (an old one, or a protocol field under data.window) is
    an error naming it."""
    with pytest.raises(ConfigError, match=f"config key '{key.split('=')[0]}' does not exist".replace(".", r"\.")):
        load_config("sim", [key])


def test_the_protocol_and_graph_sections():
    from swift_pyg.config import graph_spec, protocol, window_config

    config = load_config(
        "sim", ["graph.varphi=2", "graph.schedule.iterations=40", "protocol={name: highway, fut_sec: 3}"]
    )
    spec = graph_spec(config)
    assert spec.varphi == 2 and spec.schedule.iterations == 40 and spec.per_regime
    assert protocol(config).rmse_horizons == (1, 2, 3) and window_config(config).fut_steps == 15
    nusc = load_config("nuscenes")
    assert protocol(nusc).name == "nuscenes" and window_config(nusc).hz == 2.0
    # Without a protocol, the dataset's: nuScenes windows at 2 Hz with neighbours within 50 m.
    default = load_config(None, ["data.source=nuscenes"])
    assert protocol(default).name == "nuscenes" and window_config(default).neighbour_range == 50.0


def test_each_dataset_labels_its_regimes_with_its_own_calibration():
    from swift_pyg.config import pre_transform, regime_ovm
    from swift_pyg.flow import OptimalVelocityModel

    assert regime_ovm(load_config("ngsim")) == OptimalVelocityModel.highway()
    assert regime_ovm(load_config(None, ["data.source=nuscenes"])) == OptimalVelocityModel()
    chosen = load_config("sim", ["regimes.ovm=helbing_tilch"])
    assert regime_ovm(chosen) == OptimalVelocityModel()
    assert repr(pre_transform(chosen)) != repr(pre_transform(load_config("sim")))  # the cache key
    with pytest.raises(ConfigError, match="regimes.ovm"):
        load_config("sim", ["regimes.ovm=urban"])


def test_a_model_configuration_layers_over_a_dataset_configuration():
    """The shipped model configurations over a dataset's configuration, or model.name=...: the new model's
    arguments start afresh (SWIFT's keys of the dataset file no longer make the LSTM fail)."""
    layered = load_config(["ngsim", "lstm"])
    lstm = {"name": "lstm", "config": {"hidden": 64}, "init_from": None}
    assert layered["model"] == lstm and layered["data"]["source"] == "ngsim"
    overridden = load_config("sim", ["model.init_from=a.ckpt", "model.name=lstm", "model.config.hidden=32"])
    assert overridden["model"] == {**lstm, "config": {"hidden": 32}}  # another model: not the checkpoint of the last
    cv = load_config(["sim", "constant_velocity"])
    assert cv["model"] == {"name": "constant_velocity", "config": {}, "init_from": None}


@pytest.mark.parametrize("model_file", sorted(p.stem for p in MODELS_DIR.glob("*.yaml")))
@pytest.mark.parametrize("dataset_file", ["sim", "ngsim"])
def test_every_model_configuration_builds_its_model_over_every_dataset(dataset_file, model_file):
    from swift_pyg.train.fit import build_module

    config = load_config([dataset_file, model_file])
    module = build_module(config)
    classes = {"swift": "SWIFT", "lstm": "LSTMBaseline", "mlp": "MLPBaseline", "constant_velocity": "ConstantVelocity"}
    assert type(module.model).__name__ == classes[config["model"]["name"]]
    if config["model"]["name"] == "swift":  # an ablation changes only its own switch of the dataset file's SWIFT
        base = load_config(dataset_file)["model"]["config"]
        changed = {k for k, v in config["model"]["config"].items() if base.get(k) != v}
        assert len(changed) == 1


def test_another_dataset_starts_its_options_afresh():
    config = load_config("sim", ["data.source=commonroad", "data.raw=somewhere"])
    assert config["data"]["options"] == {} and config["data"]["window"] == {}


def test_a_source_switched_by_override_takes_that_sources_defaults(tmp_path, monkeypatch):
    """The shipped ngsim configuration with ``data.source=interaction`` is INTERACTION's: its protocol, its 50 m
    disc and its own dataset folder, as the shipped interaction configuration is."""
    monkeypatch.setenv("SWIFT_PYG_DATA", str(tmp_path))
    switched = load_config("ngsim", ["data.source=interaction", "data.raw=somewhere"])
    own = load_config("interaction", ["data.raw=somewhere"])
    for config in (switched, own):
        assert protocol(config).name == "interaction" and protocol(config).hz == 10
        window = window_config(config)
        assert window.neighbourhood == "radius" and window.neighbour_range == 50.0
        assert data_root(config) == tmp_path / "interaction"
    assert run_settings(switched) == run_settings(own)


def test_every_dataset_has_a_shipped_configuration_resolvable_by_name():
    """``--config NAME`` for every dataset of the registry and every model file; a name that is neither says which
    names there are; a path is read as a path."""
    names = named_configs()
    assert set(DATASETS) <= set(names)
    for source in DATASETS:
        config = load_config(source, [] if not DATASETS[source].needs_raw else ["data.raw=somewhere"])
        assert config["data"]["source"] == source
        assert protocol(config).name == DATASETS[source].protocol
    with pytest.raises(ConfigError, match="did you mean 'sim'.*shipped: .*sim, .*lstm"):
        load_config("simm")
    with pytest.raises(ConfigError, match="does not exist"):
        load_config("configs/sim.yaml")  # the folder of earlier versions: a path, not found


@pytest.mark.reliability("side effects", "handled")
def test_a_relative_path_in_a_file_is_read_from_the_files_folder(tmp_path, monkeypatch):
    """``data.root`` / ``data.raw`` written relative in a configuration file name folders beside the file,
    wherever the command runs; on the command line they stay relative to the working directory; unset, the
    dataset lives in the data home, never in the working directory."""
    (tmp_path / "project").mkdir()
    file = tmp_path / "project" / "run.yaml"
    file.write_text("data: {source: ngsim, raw: recordings/us101, root: cache}\n")
    monkeypatch.chdir(tmp_path)
    config = load_config(str(file))
    assert config["data"]["raw"] == str(tmp_path / "project" / "recordings" / "us101")
    assert data_root(config) == tmp_path / "project" / "cache"
    assert load_config(str(file), ["data.root=here"])["data"]["root"] == "here"
    monkeypatch.setenv("SWIFT_PYG_DATA", str(tmp_path / "home"))
    assert data_root(load_config("sim")) == tmp_path / "home" / "sim"
    monkeypatch.delenv("SWIFT_PYG_DATA")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert data_root(load_config("sim")) == tmp_path / "xdg" / "swift_pyg" / "sim"


def test_the_data_seed_is_the_runs_unless_set():
    from swift_pyg.config import data_seed

    assert data_seed(load_config(None, ["seed=3"])) == 3
    assert data_seed(load_config(None, ["seed=3", "data.seed=0"])) == 0  # one dataset for runs of several seeds


def test_a_protocol_field_changes_the_protocol_in_force():
    from swift_pyg.config import protocol

    config = load_config("sim", ["protocol.loss_weights=[1.0,0.1,0.1]"])
    assert protocol(config).name == "highway" and protocol(config).loss_weights == (1.0, 0.1, 0.1)
    nuscenes = load_config("nuscenes", ["protocol.loss_weights=[1.0,0.1,0.1]"])
    assert protocol(nuscenes).name == "nuscenes" and protocol(nuscenes).ade_k == (5, 1)
    mapping = load_config(None, ["protocol={name: highway, fut_sec: 3}", "protocol.loss_weights=[1.0,0.1,0.1]"])
    assert protocol(mapping).fut_sec == 3 and protocol(mapping).loss_weights == (1.0, 0.1, 0.1)


@pytest.mark.reliability("values", "clear error")
def test_lightning_trainer_arguments_pass_through_checked_against_its_signature():
    """Any argument of Lightning's Trainer is a ``trainer.*`` key, typed by Lightning's default; a misspelt one
    names the closest; the arguments swift_pyg sets itself name the key that sets them."""
    config = load_config("sim", ["trainer.accumulate_grad_batches=4", "trainer.detect_anomaly=true"])
    assert config["trainer"]["accumulate_grad_batches"] == 4
    with pytest.raises(ConfigError, match="'trainer.accumulate_grad_batches': 'four' is not a whole number"):
        load_config("sim", ["trainer.accumulate_grad_batches=four"])
    with pytest.raises(ConfigError, match="did you mean 'trainer.accumulate_grad_batches'"):
        load_config("sim", ["trainer.acumulate_grad_batches=4"])
    with pytest.raises(ConfigError, match="'trainer.logger': swift_pyg sets it \\(through trainer.tensorboard\\)"):
        load_config("sim", ["trainer.logger=wandb"])


def test_a_run_folder_whose_settings_cannot_be_resolved_is_another_run(tmp_path):
    """A run folder of an earlier version (a model configuration the model no longer takes) or a damaged
    config.yaml: its settings are named as the change, never a traceback."""
    from swift_pyg.config.settings import config_changes

    (tmp_path / "config.yaml").write_text("model: {name: swift, config: {hidden: 64}}\\nprotocol: highway\\n"
                                          "data: {source: sim, window: {}}\\n")  # fmt: skip
    (changed,) = config_changes(load_config("sim"), tmp_path)
    assert "config.yaml (its settings cannot be resolved" in changed
